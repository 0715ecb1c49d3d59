<?xml version="1.0"?>
<opencv_storage>
<name>primitives</name>
<links>
  <_>
    <name>forearm</name>
    <joint>elbow</joint>
    <length>0.26</length>
    <mesh>
      <primitive>truncated_cone</primitive>
      <radius_proximal>0.038</radius_proximal>
      <segments>6</segments>
      <rings>1</rings></mesh></_>
  <_>
    <name>thumb</name>
    <parent>forearm</parent>
    <joint>thumb_base</joint>
    <length>0.05</length>
    <joint_in_parent>0.02 0 0.2</joint_in_parent>
    <!-- a comment -->
    <mesh>
      <primitive>capsule</primitive>
      <radius_proximal>0.01</radius_proximal>
      <radius_distal>0.008</radius_distal>
      <segments>3</segments>
      <rings>1</rings></mesh></_></links>
</opencv_storage>
