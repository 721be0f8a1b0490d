file(GLOB VCM_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
find_package(JPEG REQUIRED)  # the video camera's encoder (libjpeg-turbo)
vcm_module(sim SOURCES ${VCM_SIM_SOURCES} PUBLIC_DEPS vcm_core PRIVATE_DEPS JPEG::JPEG)
# The camera's loops vectorise only when comparisons may be assumed not to trap and sqrt not to set
# errno; this changes no result (nothing reads the exception flags or errno). No contraction into
# fused multiply-adds: every target_clones version renders the same image bit for bit.
set_source_files_properties(src/stereo_camera.cpp PROPERTIES COMPILE_OPTIONS
                            "-fno-trapping-math;-fno-math-errno;-ffp-contract=off")
