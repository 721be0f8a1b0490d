# vcm_module(NAME SOURCES ... DEPS ...): one library per module folder, exported as vcm::NAME.
function(vcm_module name)
  cmake_parse_arguments(M "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(vcm_${name} ${M_SOURCES})
  add_library(vcm::${name} ALIAS vcm_${name})
  set_target_properties(vcm_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME vcm_${name})
  target_include_directories(vcm_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(vcm_${name} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  install(TARGETS vcm_${name} EXPORT vcmTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
