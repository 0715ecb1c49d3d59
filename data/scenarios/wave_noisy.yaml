%YAML:1.0
---
# A waving forearm, grey frames with camera noise sigma = 2 grey levels.
# Keyframed: the elbow bends up, waves three times and comes down.
name: wave_noisy
model: ../models/right_arm.yaml
camera: ../cameras/seed_640x480.yaml
dimensions:
  - { link: upper_arm, length: 0.29, radius_proximal: 0.046, radius_distal: 0.038 }
  - { link: forearm, length: 0.25, radius_proximal: 0.036, radius_distal: 0.027 }
appearance:
  - { link: upper_arm, texture: ../textures/starry_night.jpg }
  - { link: forearm, texture: ../textures/fruits.jpg }
background: ../textures/background_table.jpg
frames: 300
fps: 30
noise_sigma: 2.0
seed: 7
color: 0
supersampling: 3
trajectory:
  root_position: [ -0.20, -0.20, 1.50 ]
  root_rotation: [ -1.461515, -1.023364, -1.461515 ]   # 20 degrees right of down
  initial_rotations:
    forearm: [ -1.2, 0., 0. ]
  keyframes:
    - { frame: 0 }
    - { frame: 60, rotations: { upper_arm: [ 0.15, 0.10, 0. ], forearm: [ -0.50, 0., 0.20 ] } }
    - { frame: 90, rotations: { upper_arm: [ 0.15, 0.10, 0. ], forearm: [ -0.10, 0., -0.10 ] } }
    - { frame: 120, rotations: { upper_arm: [ 0.15, 0.10, 0. ], forearm: [ -0.50, 0., 0.20 ] } }
    - { frame: 150, rotations: { upper_arm: [ 0.15, 0.10, 0. ], forearm: [ -0.10, 0., -0.10 ] } }
    - { frame: 180, rotations: { upper_arm: [ 0.15, 0.10, 0. ], forearm: [ -0.50, 0., 0.20 ] } }
    - { frame: 240, rotations: { upper_arm: [ 0.05, -0.10, 0. ], forearm: [ -0.20, 0.10, 0. ] } }
    - { frame: 299, root_translation: [ 0.03, 0., 0.02 ] }
  oscillations:
    - { target: root, axis: 1, amplitude: 0.010, period: 75 }
