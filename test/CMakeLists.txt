find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per module folder: test/<module>/*.cpp -> test_<module>.
function(vcm_test_folder folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(test_${folder} ${srcs})
  target_link_libraries(test_${folder} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  # test/ and bench/ (the planning tests share the benchmark's independent path checker).
  target_include_directories(test_${folder} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                    ${PROJECT_SOURCE_DIR}/bench)
  target_compile_definitions(test_${folder} PRIVATE
    VCM_DATA_DIR="${VCM_DATA_DIR}"
    VCM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VCM_BINARY="$<TARGET_FILE:vcm>"
    VCM_OCU_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}/ocu")
  # Labelled with the executable's name: scripts/dev asan|tsan pick suites with ctest -L.
  gtest_discover_tests(test_${folder} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
                       LABELS test_${folder})
endfunction()

find_package(PNG REQUIRED)  # test/perception reads the Aloe stereo pair
find_package(JPEG REQUIRED)  # test/sim and test/perception decode JPEG
vcm_test_folder(core vcm_core)
vcm_test_folder(sim vcm_sim JPEG::JPEG)
vcm_test_folder(drivers vcm_drivers_sim nlohmann_json::nlohmann_json)
vcm_test_folder(estimation vcm_estimation vcm_app)
vcm_test_folder(control vcm_control vcm_mpc)
vcm_test_folder(perception vcm_perception vcm_drivers_sim PNG::PNG JPEG::JPEG)
vcm_test_folder(app vcm_app nlohmann_json::nlohmann_json)
vcm_test_folder(mpc vcm_app)
vcm_test_folder(planning vcm_planning nlohmann_json::nlohmann_json)
vcm_test_folder(ocu vcm_ocu nlohmann_json::nlohmann_json)
# `vcm vehicle` and `vcm drive` on loopback (real time: a few seconds to half a minute each).
vcm_test_folder(wire vcm_drivers nlohmann_json::nlohmann_json Threads::Threads)

# find_package(vcm) after cmake --install works for another project.
add_test(NAME Install.FindPackageConsumer
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install_check -P
                 ${CMAKE_CURRENT_SOURCE_DIR}/install/run.cmake)
set_tests_properties(Install.FindPackageConsumer PROPERTIES TIMEOUT 600)

# The vehicle-side runtime alone: test_autonomy links vcm_autonomy, and nothing of the simulator
# may be among its dynamic dependencies.
vcm_test_folder(autonomy vcm_autonomy)
add_test(NAME Autonomy.LinksWithoutTheSimulator
         COMMAND sh -c "ldd \"$1\" > /dev/null && ! ldd \"$1\" | grep -q 'libvcm_sim\\|libvcm_drivers_sim\\|libvcm_app'" sh $<TARGET_FILE:test_autonomy>)
set_tests_properties(Autonomy.LinksWithoutTheSimulator PROPERTIES LABELS test_autonomy)
