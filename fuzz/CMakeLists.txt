# Fuzz targets: one per parser, each a fuzz/<name>.cpp defining LLVMFuzzerTestOneInput.
#  - With the tests (any compiler): fuzz_replay_<name>, the target with replay_main.cpp, and a
#    ctest of the same name that replays fuzz/corpus/<name>/ and fuzz/regressions/<name>/.
#  - With VCM_BUILD_FUZZ=ON and clang: fuzz_<name>, a libFuzzer binary with ASan and UBSan; the
#    project's libraries get the same instrumentation (configure with BUILD_SHARED_LIBS=OFF).
option(VCM_BUILD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

set(VCM_FUZZ_ENGINE OFF)
if(VCM_BUILD_FUZZ)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    if(VCM_BUILD_TESTS OR VCM_BUILD_BENCH)
      # The instrumented libraries need the sanitizer runtimes in every program that links them.
      message(FATAL_ERROR "VCM_BUILD_FUZZ instruments the libraries: configure it in a build "
                          "folder of its own with -DVCM_BUILD_TESTS=OFF -DVCM_BUILD_BENCH=OFF")
    endif()
    set(VCM_FUZZ_ENGINE ON)
    set(VCM_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined)
    foreach(lib core sim drivers drivers_sim estimation control perception mpc planning ocu
                autonomy app)
      if(TARGET vcm_${lib})
        target_compile_options(vcm_${lib} PRIVATE -fsanitize=fuzzer-no-link ${VCM_FUZZ_SANITIZERS}
                                                  -fno-omit-frame-pointer)
        target_link_options(vcm_${lib} PRIVATE ${VCM_FUZZ_SANITIZERS})
      endif()
    endforeach()
    add_custom_target(fuzz_targets)
  else()
    message(WARNING "VCM_BUILD_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++): "
                    "only the corpus replays are built")
  endif()
endif()

# vcm_fuzz(NAME LIBS...): fuzz/NAME.cpp against the libraries.
function(vcm_fuzz name)
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  set(config_dir VCM_FUZZ_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
  if(VCM_BUILD_TESTS)
    add_executable(fuzz_replay_${name} ${src} replay_main.cpp)
    target_link_libraries(fuzz_replay_${name} PRIVATE ${ARGN})
    target_compile_definitions(fuzz_replay_${name} PRIVATE ${config_dir})
    set(dirs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
      list(APPEND dirs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    endif()
    add_test(NAME fuzz_replay_${name} COMMAND fuzz_replay_${name} ${dirs})
    set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 300 LABELS fuzz_replay)
  endif()
  if(VCM_FUZZ_ENGINE)
    add_executable(fuzz_${name} ${src})
    target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
    target_compile_definitions(fuzz_${name} PRIVATE ${config_dir})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${VCM_FUZZ_SANITIZERS}
                                                -fno-omit-frame-pointer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${VCM_FUZZ_SANITIZERS})
    add_dependencies(fuzz_targets fuzz_${name})
  endif()
endfunction()

vcm_fuzz(nmea vcm_drivers)
vcm_fuzz(gpsd_json vcm_drivers)
vcm_fuzz(can_frames vcm_drivers)
vcm_fuzz(sensor_stream vcm_drivers)
vcm_fuzz(scenario vcm_app)
vcm_fuzz(rule_config vcm_control)
vcm_fuzz(pid_config vcm_control)
vcm_fuzz(mpc_config vcm_mpc)
vcm_fuzz(estimator_config vcm_estimation)
vcm_fuzz(vehicle_config vcm_autonomy vcm_sim)
vcm_fuzz(calibration vcm_mpc)
vcm_fuzz(map_server vcm_planning)
vcm_fuzz(movingai vcm_planning)
vcm_fuzz(pcd vcm_perception)
vcm_fuzz(ocu_messages vcm_ocu vcm_autonomy)
vcm_fuzz(selector_table vcm_autonomy)
vcm_fuzz(health_table vcm_autonomy)
