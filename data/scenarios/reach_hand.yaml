%YAML:1.0
---
# Reaching towards the camera with a hand (three links): motion in depth,
# a forearm roll, wrist flexion. Colour frames, camera noise sigma = 1.
name: reach_hand
model: ../models/right_arm_hand.yaml
camera: ../cameras/seed_640x480.yaml
dimensions:
  - { link: upper_arm, length: 0.32, radius_proximal: 0.052, radius_distal: 0.042 }
  - { link: forearm, length: 0.28, radius_proximal: 0.040, radius_distal: 0.030 }
  - { link: hand, length: 0.19, radius_proximal: 0.046, radius_distal: 0.018 }
appearance:
  - { link: upper_arm, texture: ../textures/circuit_board.jpg }
  - { link: forearm, texture: ../textures/fabric_floral_b.jpg }
  - { link: hand, texture: ../textures/fur.jpg }
background: ../textures/background_home.jpg
frames: 300
fps: 30
noise_sigma: 1.0
seed: 3
color: 1
supersampling: 3
trajectory:
  root_position: [ -0.25, -0.25, 1.60 ]
  root_rotation: [ -1.336604, -1.121544, -1.336604 ]   # 10 degrees right of down
  initial_rotations:
    forearm: [ -1.0, 0., 0. ]
    hand: [ 0.3, 0., 0. ]
  keyframes:
    - { frame: 0 }
    - { frame: 100, root_translation: [ 0.02, 0.01, -0.08 ], rotations: { upper_arm: [ 0.2, -0.35, 0. ], forearm: [ 0.3, 0., 0.6 ], hand: [ -0.4, 0.2, 0. ] } }
    - { frame: 200, root_translation: [ 0.04, 0.00, -0.12 ], rotations: { upper_arm: [ 0.1, -0.50, 0. ], forearm: [ 0.5, 0.1, 0.9 ], hand: [ 0.2, -0.2, 0. ] } }
    - { frame: 299, root_translation: [ 0.01, 0.00, -0.02 ], rotations: { upper_arm: [ 0.0, -0.10, 0. ], forearm: [ 0.1, 0., 0.2 ], hand: [ 0.0, 0.0, 0. ] } }
