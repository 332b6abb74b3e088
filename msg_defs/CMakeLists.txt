cmake_minimum_required(VERSION 3.8)
project(hump_predictor_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/WindObservation.msg"
  "msg/ReleaseEvent.msg"
  "msg/SpeedMeasurement.msg"
  "msg/SpeedEnvelope.msg"
  "msg/TrackOccupancy.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)

ament_package()

# Workaround for ROS 2 installed from PyPI wheels only; a no-op in a real ROS
# install (it changes nothing unless an imported target points at an include
# directory that does not exist). See cmake/pypi_wheel_include_fix.cmake.
include("${CMAKE_CURRENT_SOURCE_DIR}/cmake/pypi_wheel_include_fix.cmake")
