// The `sim` payload backend: the simulator's pan-tilt head and switched loads
// (vcm/sim/payloads.hpp) behind the Payloads interface.
#pragma once

#include <memory>

#include "vcm/drivers/payloads.hpp"
#include "vcm/sim/simulator.hpp"

namespace vcm::drivers {

/// The limits of a simulated head (its parameters in radians).
PanTiltLimits limits_of(const sim::PanTiltParams& p);

/// The payloads of `sim` at its current time; nullptr when it has none enabled. The simulator
/// must outlive them.
std::unique_ptr<Payloads> make_sim_payloads(sim::Simulator& sim);

}  // namespace vcm::drivers
