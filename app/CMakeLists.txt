file(GLOB VCM_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM VCM_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
vcm_module(app SOURCES ${VCM_APP_SOURCES}
           PUBLIC_DEPS vcm_core vcm_sim vcm_drivers vcm_estimation vcm_control vcm_mpc vcm_planning vcm_perception
           PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(vcm_app PRIVATE
  VCM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  VCM_INSTALLED_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/vcm/config"
  VCM_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts"
  VCM_INSTALLED_SCRIPTS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/vcm/scripts")
add_executable(vcm src/main.cpp)
target_link_libraries(vcm PRIVATE vcm_app CLI11::CLI11)
install(TARGETS vcm EXPORT vcmTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The built-in default scenario is config/scenarios/default.yaml, compiled in.
file(READ ${PROJECT_SOURCE_DIR}/config/scenarios/default.yaml VCM_DEFAULT_SCENARIO_YAML)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/default_scenario_yaml.hpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/default_scenario_yaml.hpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${PROJECT_SOURCE_DIR}/config/scenarios/default.yaml)
target_include_directories(vcm_app PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
