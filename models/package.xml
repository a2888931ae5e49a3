<?xml version="1.0"?>
<package format="2">
  <name>drake_srs</name>
  <version>0.1.0</version>
  <description>Models for drake_srs: the Mitsubishi PA-10 (PA10-7C) arm and its scene.</description>
  <maintainer email="drake-srs@example.org">drake_srs developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
