cmake_minimum_required(VERSION 3.16)
project(btr_lcm LANGUAGES CXX)

# Replay and recording of demonstrations for robots that speak LCM.
#   cmake -S examples_cpp/lcm -B build -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

option(BTR_LCM_TEST_TOOLS "Build btr-lcm-probe, the test driver used by scripts/test-lcm.sh" ON)

find_package(btr REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# Debian's liblcm ships neither a CMake package nor a usable pkg-config file
# (lcm.pc requires glib's development files, which the C++ API does not need).
find_path(LCM_INCLUDE_DIR lcm/lcm-cpp.hpp REQUIRED)
find_library(LCM_LIBRARY lcm REQUIRED)
find_program(LCM_GEN lcm-gen REQUIRED)
add_library(lcm::lcm UNKNOWN IMPORTED)
set_target_properties(lcm::lcm PROPERTIES
  IMPORTED_LOCATION "${LCM_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${LCM_INCLUDE_DIR}")

# C++ bindings of the message types, generated at build time.
set(BTR_LCM_TYPES sensors_t command_t status_t reset_t sim_request_t sim_report_t)
set(BTR_LCM_GEN_DIR "${CMAKE_CURRENT_BINARY_DIR}/lcmtypes")
set(type_sources "")
set(type_headers "")
foreach(type IN LISTS BTR_LCM_TYPES)
  list(APPEND type_sources "${CMAKE_CURRENT_SOURCE_DIR}/types/${type}.lcm")
  list(APPEND type_headers "${BTR_LCM_GEN_DIR}/btr/${type}.hpp")
endforeach()
add_custom_command(
  OUTPUT ${type_headers}
  COMMAND "${LCM_GEN}" --cpp --cpp-std c++11 --cpp-hpath "${BTR_LCM_GEN_DIR}" ${type_sources}
  DEPENDS ${type_sources}
  COMMENT "Generating C++ bindings of the btr LCM types"
  VERBATIM)
add_custom_target(btr_lcm_types_gen DEPENDS ${type_headers})
add_library(btr_lcm_types INTERFACE)
add_dependencies(btr_lcm_types btr_lcm_types_gen)
target_include_directories(btr_lcm_types INTERFACE "${BTR_LCM_GEN_DIR}")
target_link_libraries(btr_lcm_types INTERFACE lcm::lcm)

function(btr_lcm_program name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE btr_lcm_types nlohmann_json::nlohmann_json ${ARGN})
  target_compile_options(${name} PRIVATE -Wall -Wextra -Werror)
  # installed programs keep the library's directory in their RPATH, as in the build tree
  set_target_properties(${name} PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE)
endfunction()

btr_lcm_program(btr-lcm-replay src/btr_lcm_replay.cpp btr::btr)
btr_lcm_program(btr-lcm-record src/btr_lcm_record.cpp btr::btr)
# The simulated robot's bridge (btr-sim robot on LCM); it makes no btr call,
# the library's headers come with cli.hpp.
btr_lcm_program(btr-lcm-sim src/btr_lcm_sim.cpp btr::btr)
foreach(program btr-lcm-replay btr-lcm-record btr-lcm-sim)
  target_include_directories(${program} PRIVATE
    "${CMAKE_CURRENT_SOURCE_DIR}/src"
    "${CMAKE_CURRENT_SOURCE_DIR}/../common")
endforeach()
install(TARGETS btr-lcm-replay btr-lcm-record btr-lcm-sim RUNTIME DESTINATION bin)

if(BTR_LCM_TEST_TOOLS)
  # It replays the demo sets itself too, to check the answers (btr::btr).
  btr_lcm_program(btr-lcm-probe test/btr_lcm_probe.cpp btr::btr)
  # Checked decoding on hostile bytes, under AddressSanitizer and UBSan.
  btr_lcm_program(btr-lcm-wire-test test/wire_test.cpp)
  # btr_check.hpp, the harness of the project's C++ tests.
  target_include_directories(btr-lcm-wire-test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src"
    "${CMAKE_CURRENT_SOURCE_DIR}/../../testkit/cpp")
  target_compile_options(btr-lcm-wire-test PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
  target_link_options(btr-lcm-wire-test PRIVATE -fsanitize=address,undefined)
endif()
