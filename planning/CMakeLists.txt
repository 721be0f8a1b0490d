# Planning: map file formats, the exact grid collision checker, grid search and OMPL planners.
# OMPL is linked PRIVATE and its headers are used only in planning/src/ompl_backend.cpp.
find_package(ompl REQUIRED)
file(GLOB VCM_PLANNING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
vcm_module(planning SOURCES ${VCM_PLANNING_SOURCES} PUBLIC_DEPS vcm_core
           PRIVATE_DEPS ${OMPL_LIBRARIES})
# Only the OMPL folder itself (OMPL_INCLUDE_DIRS also lists /usr/include, which breaks
# #include_next in the C++ headers); SYSTEM keeps OMPL's own warnings out of ours.
target_include_directories(vcm_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIR})
