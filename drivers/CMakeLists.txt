# vcm_drivers: the device interfaces and the backends that need no simulator (NMEA 0183, serial
# ports); vcm_drivers_sim: the `sim` backend over an in-process simulator.
file(GLOB VCM_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM VCM_DRIVERS_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/sim_backend.cpp)
vcm_module(drivers SOURCES ${VCM_DRIVERS_SOURCES} PUBLIC_DEPS vcm_core
           PRIVATE_DEPS nlohmann_json::nlohmann_json)
vcm_module(drivers_sim SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/sim_backend.cpp
           PUBLIC_DEPS vcm_drivers vcm_sim)
