%YAML:1.0
---
# real_cmu_jumps_slow with every effect at once, and noise sigma 2.
# Motion: 01_01.bvh from /usr/share/assimp/models/BVH (Debian's assimp-testmodels;
# see data/scenarios/README.md for the clips' origin and acknowledgement).
name: real_fx_combined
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
noise_sigma: 2.0
seed: 1
color: 1
supersampling: 3
motion:
  file: /usr/share/assimp/models/BVH/01_01.bvh
  joint_nodes: { shoulder: RightArm, elbow: RightForeArm, wrist: RightHand }
  start: 13.4  # seconds
  time_scale: 0.5
  unit_scale: 0.056444
camera_placement: { mode: arm_plane, arm_pixels: 250, margin_pixels: 10 }
illumination: { gain: [0.8, 1.2], offset: [-10, 10] }  # drifts over the clip
shading: { ambient: 0.3 }  # Lambert, light at the camera
motion_blur: { samples: 16, shutter: 0.5 }  # a 180-degree shutter
# A moving background: opencv-doc's video of people walking.
background_video: /usr/share/doc/opencv-doc/examples/data/vtest.avi
