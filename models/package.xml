<?xml version="1.0"?>
<package format="2">
  <name>igrip_drake_models</name>
  <version>0.1.0</version>
  <description>
    Object catalogue of igrip-drake (the four YCB objects of the i-GRIP study:
    mesh sources, grip zones, colours). Lets models resolve as
    package://igrip_drake_models/... in Drake.
  </description>
  <maintainer email="igrip-drake@example.org">igrip-drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
