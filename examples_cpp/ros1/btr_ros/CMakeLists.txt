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

# The replay loop and the zero-command rules (btr_replay_loop.hpp, btr_safety.hpp)
# are shared with the other middleware examples in examples_cpp/common. A
# package linked into the workspace (ln -s) finds them by itself; for a copy,
# set this variable.
get_filename_component(_btr_ros_source "${CMAKE_CURRENT_SOURCE_DIR}" REALPATH)
set(BTR_EXAMPLES_COMMON_DIR "${_btr_ros_source}/../../common"
  CACHE PATH "directory holding btr_replay_loop.hpp (examples_cpp/common of the btr repository)")
if(NOT EXISTS "${BTR_EXAMPLES_COMMON_DIR}/btr_replay_loop.hpp")
  message(FATAL_ERROR "btr_replay_loop.hpp not found in ${BTR_EXAMPLES_COMMON_DIR}: link btr_ros into the "
    "workspace with ln -s, or pass -DBTR_EXAMPLES_COMMON_DIR=<btr repository>/examples_cpp/common")
endif()

catkin_package(CATKIN_DEPENDS roscpp std_msgs geometry_msgs sensor_msgs std_srvs diagnostic_updater)

# What both nodes share: the sensor inputs and adapters, ~demos, cmd_vel.
add_library(btr_ros_inputs STATIC src/inputs.cpp src/node_common.cpp)
# The replay node (btr_node) and the record node (btr_record_node).
add_executable(btr_node src/replay_main.cpp src/replay_node.cpp)
add_executable(btr_record_node src/record_main.cpp src/record_node.cpp)
foreach(target btr_ros_inputs btr_node btr_record_node)
  target_include_directories(${target} PRIVATE src "${BTR_EXAMPLES_COMMON_DIR}")
  target_include_directories(${target} SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(${target} PRIVATE btr::btr ${catkin_LIBRARIES})
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(BTR_ROS_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endforeach()
target_link_libraries(btr_node PRIVATE btr_ros_inputs)
target_link_libraries(btr_record_node PRIVATE btr_ros_inputs)
set_target_properties(btr_node btr_record_node PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE)

install(TARGETS btr_node btr_record_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# The simulated robot on topics (rospy): sim_bridge.py (scripts/sim-closed-loop.sh), sim_demo.py and
# sim_robot.py (sim_demo.launch, sim_robot.launch).
catkin_install_python(PROGRAMS scripts/sim_bridge.py scripts/sim_demo.py scripts/sim_robot.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
