%YAML:1.0
---
# The seed's synthetic benchmark: a right arm (upper arm + forearm, adult
# dimensions), 400 frames of 640x480, textured from real photographs. The
# trajectory is tuned so the largest frame-to-frame displacement is about
# 0.5 / 1.15 / 1.89 cm (3-D) and 2.22 / 4.95 / 9.15 px (image) at the
# shoulder / elbow / wrist. Frame 0: both links parallel to the image plane,
# forearm roll at the model's default. Units: metres, radians; period in frames.
name: seed_arm
model: ../models/right_arm.yaml
camera: ../cameras/seed_640x480.yaml
dimensions:
  - { link: upper_arm, length: 0.31, radius_proximal: 0.050, radius_distal: 0.041 }
  - { link: forearm, length: 0.27, radius_proximal: 0.039, radius_distal: 0.029 }
appearance:
  - { link: upper_arm, texture: ../textures/fabric_floral.jpg }
  - { link: forearm, texture: ../textures/fur.jpg }
background: ../textures/background_building.jpg
frames: 400
fps: 30
noise_sigma: 0.5
seed: 1
color: 1
supersampling: 3
trajectory:
  # cam_from_upper_arm at frame 0: shoulder position (m) and rotation vector
  # (the upper arm points 25 degrees right of straight down, its link x axis
  # along the optical axis, so it lies in a plane parallel to the image).
  root_position: [ -0.2086, -0.3024, 1.5279 ]
  root_rotation: [ -1.522907, -0.970199, -1.522907 ]
  # The elbow bent by 50 degrees within that plane.
  initial_rotations:
    forearm: [ -0.872665, 0., 0. ]
  oscillations:
    - { target: root, axis: 0, amplitude: 0.1271, period: 160 }
    - { target: root, axis: 1, amplitude: 0.0288, period: 200, phase: 0.7 }
    - { target: root, axis: 2, amplitude: 0.0075, period: 250 }
    - { target: upper_arm, axis: 0, amplitude: 0.9121, period: 180 }
    - { target: upper_arm, axis: 1, amplitude: 0.3123, period: 220 }
    - { target: forearm, axis: 0, amplitude: 0.2807, period: 130 }
    - { target: forearm, axis: 2, amplitude: 0.2135, period: 170 }
