# vcm_autonomy: the vehicle-side runtime (Autonomy, the supervisor, the controller and estimator
# factories); it links the device interfaces, never the simulator. vcm_app: the simulation
# harness, trials, identification and the command line, on top of it and vcm_sim.
set(VCM_AUTONOMY_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/autonomy.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/src/supervisor.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/src/controller_selector.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/src/health_monitor.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/src/vehicle.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/src/mission_file.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/src/drive.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/src/recording.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/src/stall_log.cpp)
vcm_module(autonomy SOURCES ${VCM_AUTONOMY_SOURCES}
           PUBLIC_DEPS vcm_core vcm_drivers vcm_estimation vcm_control vcm_mpc vcm_planning
                       vcm_perception
           PRIVATE_DEPS vcm_ocu nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(vcm_autonomy PRIVATE
  VCM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  VCM_INSTALLED_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/vcm/config")

file(GLOB VCM_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM VCM_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/alloc_count.cpp ${VCM_AUTONOMY_SOURCES})
vcm_module(app SOURCES ${VCM_APP_SOURCES}
           PUBLIC_DEPS vcm_autonomy vcm_sim vcm_drivers_sim
           PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(vcm_app PRIVATE
  VCM_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts"
  VCM_INSTALLED_SCRIPTS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/vcm/scripts")
add_executable(vcm src/main.cpp src/alloc_count.cpp)
set_target_properties(vcm PROPERTIES ENABLE_EXPORTS ON)  # vcm_thread_allocations for vcm drive
target_link_libraries(vcm PRIVATE vcm_app CLI11::CLI11)
install(TARGETS vcm EXPORT vcmTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The built-in default scenario is config/scenarios/default.yaml, compiled in.
file(READ ${PROJECT_SOURCE_DIR}/config/scenarios/default.yaml VCM_DEFAULT_SCENARIO_YAML)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/default_scenario_yaml.hpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/default_scenario_yaml.hpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${PROJECT_SOURCE_DIR}/config/scenarios/default.yaml)
target_include_directories(vcm_app PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_include_directories(vcm_autonomy PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
