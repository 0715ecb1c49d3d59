%YAML:1.0
---
# Boxing_Toes, a calm stretch at real speed.
# Motion: Boxing_Toes.bvh from /usr/share/assimp/models/BVH (Debian's assimp-testmodels;
# see data/scenarios/README.md for the clips' origin and acknowledgement).
name: real_boxing_calm
model: ../models/right_arm.yaml
camera: ../cameras/seed_640x480.yaml
dimensions:  # lengths are the skeleton's bones
  - { link: upper_arm, radius_proximal: 0.050, radius_distal: 0.041 }
  - { link: forearm, radius_proximal: 0.039, radius_distal: 0.029 }
appearance:
  - { link: upper_arm, texture: ../textures/fabric_floral.jpg }
  - { link: forearm, texture: ../textures/fur.jpg }
background: ../textures/background_building.jpg
frames: 150
fps: 30
noise_sigma: 1.0
seed: 1
color: 1
supersampling: 3
motion:
  file: /usr/share/assimp/models/BVH/Boxing_Toes.bvh
  joint_nodes: { shoulder: RightShoulder, elbow: RightElbow, wrist: RightWrist }
  start: 25  # seconds
  time_scale: 1
  unit_scale: 0.010000
camera_placement: { mode: arm_plane, arm_pixels: 300, margin_pixels: 10 }
