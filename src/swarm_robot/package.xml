<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_robot</name>
  <version>0.1.0</version>
  <description>One swarm robot: a Kalman filter per anonymous neighbour, the local-interaction law
    (the paper's, or the default lattice law) and a unicycle go-to-target controller.</description>
  <maintainer email="maintainers@example.com">swarm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>swarm_msgs_py</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-filterpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
