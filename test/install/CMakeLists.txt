# A consumer of the installed package: find_package(vcm) after cmake --install.
cmake_minimum_required(VERSION 3.20)
project(vcm_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(vcm REQUIRED)
add_executable(vcm_consumer main.cpp)
target_link_libraries(vcm_consumer PRIVATE vcm::app)
