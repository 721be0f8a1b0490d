cmake_minimum_required(VERSION 3.20)
project(vcm VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(GNUInstallDirs)
option(VCM_BUILD_TESTS "Build the GoogleTest suites" ON)
option(VCM_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(VCM_WERROR "Treat warnings as errors" OFF)
# Shared module libraries: their private dependencies (Ipopt, NLopt, OMPL, PCL, Boost) stay out of
# the exported link interface, so that find_package(vcm) needs only Eigen and yaml-cpp.
option(BUILD_SHARED_LIBS "Build the module libraries as shared libraries" ON)
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(VCM_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the real test data (GPS logs, maps, point clouds, stereo); tests skip where absent")

add_compile_options(-Wall -Wextra)
if(VCM_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

include(cmake/VcmModule.cmake)

add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(drivers)
add_subdirectory(estimation)
add_subdirectory(control)
add_subdirectory(perception)
add_subdirectory(mpc)
add_subdirectory(planning)
add_subdirectory(ocu)
add_subdirectory(app)

if(VCM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(VCM_BUILD_TESTS OR VCM_BUILD_FUZZ)
  add_subdirectory(fuzz)  # corpus replays with the tests; libFuzzer targets with VCM_BUILD_FUZZ
endif()
if(VCM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Exported targets: find_package(vcm) after cmake --install.
include(CMakePackageConfigHelpers)
install(EXPORT vcmTargets NAMESPACE vcm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vcm)
configure_package_config_file(cmake/vcmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/vcmConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vcm)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vcmConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vcmConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/vcmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vcm)
install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/vcm/config)
install(FILES scripts/trial_report.py DESTINATION ${CMAKE_INSTALL_DATADIR}/vcm/scripts)
