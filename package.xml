<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hump_predictor</name>
  <version>0.1.0</version>
  <description>
    Decision support for railway hump yards: predicts the speed, time and energy envelope
    of each released cut under the current wind and publishes it as ROS 2 messages.
  </description>
  <maintainer email="maintainers@hump-predictor.invalid">hump_predictor maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>hump_predictor_msgs</depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-cryptography</exec_depend>
  <exec_depend>python3-uvicorn</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <!-- No rosdep key exists for starlette (dashboard), dask and distributed (fleet calibration)
       or playwright (browser tests): pip install them (setup.py extras_require, pinned in
       requirements/dev.txt). The engine's compiled loops (physics/_kernels.c) are built with
       the package by setup.py where a C compiler is found; without them the engine runs its
       numpy path, with the same results. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
