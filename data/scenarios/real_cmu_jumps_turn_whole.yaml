%YAML:1.0
---
# CMU 01_03 (jumps and turns), the whole clip at real speed.
# Motion: 01_03.bvh from /usr/share/assimp/models/BVH (Debian's assimp-testmodels;
# see data/scenarios/README.md for the clips' origin and acknowledgement).
name: real_cmu_jumps_turn_whole
model: ../models/right_arm.yaml
camera: ../cameras/seed_640x480.yaml
dimensions:  # lengths are the skeleton's bones
  - { link: upper_arm, radius_proximal: 0.050, radius_distal: 0.041 }
  - { link: forearm, radius_proximal: 0.039, radius_distal: 0.029 }
appearance:
  - { link: upper_arm, texture: ../textures/fabric_floral.jpg }
  - { link: forearm, texture: ../textures/fur.jpg }
background: ../textures/background_building.jpg
frames: 1125
fps: 30
noise_sigma: 1.0
seed: 1
color: 1
supersampling: 3
motion:
  file: /usr/share/assimp/models/BVH/01_03.bvh
  joint_nodes: { shoulder: RightArm, elbow: RightForeArm, wrist: RightHand }
  start: 0.05  # seconds
  time_scale: 1
  unit_scale: 0.056444
camera_placement: { mode: arm_plane, arm_pixels: 100, margin_pixels: 10 }
