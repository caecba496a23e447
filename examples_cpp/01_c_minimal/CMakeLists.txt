cmake_minimum_required(VERSION 3.16)
project(btr_c_minimal C)

find_package(btr 0.1 REQUIRED)

add_executable(c_minimal main.c)
set_target_properties(c_minimal PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
target_compile_options(c_minimal PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(c_minimal PRIVATE btr::btr m)
