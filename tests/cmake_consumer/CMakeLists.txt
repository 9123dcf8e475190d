# A C++ application outside the irmocap tree: uses only the installed package.
cmake_minimum_required(VERSION 3.20)
project(irmocap_consumer LANGUAGES CXX)
find_package(irmocap 0.1 REQUIRED)
add_executable(replay_markers main.cc)
target_link_libraries(replay_markers PRIVATE irmocap::irmocap)
