<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rod_rotor_sim</name>
  <version>0.1.0</version>
  <description>
    Virtual test rig for a rod fastening rotor on finite journal bearings (Hei and Zheng):
    a 12-DOF rotordynamics simulator with virtual proximity probes, a live analyzer,
    an MCAP recorder and replay, and offline reproduction of the paper's figures.
  </description>
  <maintainer email="rod_rotor_sim@example.org">rod_rotor_sim developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <!-- the data sets' reference classifier (rod-rotor-sim dataset evaluate) -->
  <exec_depend>python3-sklearn</exec_depend>
  <!-- mcap, mcap-ros2-support, dask, bokeh and pyarrow have no rosdep keys, and numba's
       (python3-numba) is the distribution's, older than the numba this package pins (its
       cache internals, rod_rotor_sim/_jit.py): pip install -r requirements-native.txt
       (see README, "ROS-native path") -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
