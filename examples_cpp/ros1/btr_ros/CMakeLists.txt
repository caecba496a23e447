cmake_minimum_required(VERSION 3.10)
project(btr_ros CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
option(BTR_ROS_WERROR "treat compiler warnings as errors" OFF)

find_package(catkin REQUIRED COMPONENTS
  roscpp std_msgs geometry_msgs sensor_msgs std_srvs diagnostic_updater)
# The installed btr library: pass -DCMAKE_PREFIX_PATH=<its install prefix>.
find_package(btr REQUIRED)

# btr_safety.hpp (when to send a zero command) is shared with the other
# middleware examples in examples_cpp/common. A package linked into the
# workspace (ln -s) finds it by itself; for a copy, set this variable.
get_filename_component(_btr_ros_source "${CMAKE_CURRENT_SOURCE_DIR}" REALPATH)
set(BTR_EXAMPLES_COMMON_DIR "${_btr_ros_source}/../../common"
  CACHE PATH "directory holding btr_safety.hpp (examples_cpp/common of the btr repository)")
if(NOT EXISTS "${BTR_EXAMPLES_COMMON_DIR}/btr_safety.hpp")
  message(FATAL_ERROR "btr_safety.hpp not found in ${BTR_EXAMPLES_COMMON_DIR}: link btr_ros into the "
    "workspace with ln -s, or pass -DBTR_EXAMPLES_COMMON_DIR=<btr repository>/examples_cpp/common")
endif()

catkin_package(CATKIN_DEPENDS roscpp std_msgs geometry_msgs sensor_msgs std_srvs diagnostic_updater)

add_executable(btr_node
  src/btr_node.cpp
  src/replay_node.cpp
  src/record_node.cpp
  src/inputs.cpp)
target_include_directories(btr_node PRIVATE src "${BTR_EXAMPLES_COMMON_DIR}")
target_include_directories(btr_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(btr_node PRIVATE btr::btr ${catkin_LIBRARIES})
target_compile_options(btr_node PRIVATE -Wall -Wextra)
if(BTR_ROS_WERROR)
  target_compile_options(btr_node PRIVATE -Werror)
endif()
set_target_properties(btr_node PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE)

install(TARGETS btr_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# The simulated robot's bridge (sim_bridge.py, rospy), for sim_demo.launch and scripts/sim-closed-loop.sh.
catkin_install_python(PROGRAMS scripts/sim_bridge.py scripts/sim_demo.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
