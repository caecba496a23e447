cmake_minimum_required(VERSION 3.16)
project(btr_cpp_replay CXX)

find_package(btr 0.1 REQUIRED)

add_executable(cpp_replay main.cpp)
set_target_properties(cpp_replay PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_compile_options(cpp_replay PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(cpp_replay PRIVATE btr::btr)
