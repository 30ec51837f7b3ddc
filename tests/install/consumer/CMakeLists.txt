# A program outside the ductus tree that uses the installed CMake package (tests/install/consumer.sh):
# find_package(ductus CONFIG REQUIRED) and the exported targets, nothing from the source tree.
cmake_minimum_required(VERSION 3.22)
project(ductus_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(ductus 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ductus::planner ductus::motion ductus::firmware_link ductus::drivers ductus::sim)
