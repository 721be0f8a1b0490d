mass_kg: 14000
