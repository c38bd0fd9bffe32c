<?xml version="1.0"?>
<!-- Registers models/ as package://ipd_drake_models/... with Drake's PackageMap
     (see ipd_drake/resources.py::configure_parser). Everything in here is local: no model
     references another package, so parsing never fetches anything over the network. -->
<package format="2">
  <name>ipd_drake_models</name>
  <version>0.1.0</version>
  <description>Robot and scene models for ipd_drake (Sawyer arm, table-top workcell).</description>
  <maintainer email="noreply@example.com">ipd_drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
