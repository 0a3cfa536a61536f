<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tdirb_ros</name>
  <version>0.1.0</version>
  <description>
    Quasi-static internal loads of the tapered double-inner-ring roller bearing (TDIRB) of a
    direct-drive wind turbine main shaft: per-roller raceway and flange loads, contact pressure
    and non-contact zone, live from shaft wrench and misalignment topics or offline from bags.
  </description>
  <maintainer email="maintainers@tdirb-ros.invalid">tdirb_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- What the package imports; rosbags (tdirb replay) is not a rosdep key: pip install it
       (README, "ROS users"). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
