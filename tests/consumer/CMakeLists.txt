# A downstream project: finds the installed quatvk package and links quatvk::quatvk.
cmake_minimum_required(VERSION 3.20)
project(quatvk_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(quatvk 0.1 REQUIRED CONFIG)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE quatvk::quatvk)
