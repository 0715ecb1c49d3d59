%YAML:1.0
---
# A right arm: upper arm (shoulder to elbow) and forearm (elbow to wrist).
# Link frames: origin at the proximal joint, +z along the limb (README "Model file").
# Lengths and radii are adult defaults; scenarios and init.yaml scale them.
name: right_arm
links:
  - name: upper_arm
    joint: shoulder
    end: elbow
    length: 0.30
    mesh: { primitive: capsule, radius_proximal: 0.048, radius_distal: 0.040, segments: 48, rings: 32 }
  - name: forearm
    parent: upper_arm
    joint: elbow
    end: wrist
    length: 0.26
    mesh: { primitive: capsule, radius_proximal: 0.038, radius_distal: 0.028, segments: 48, rings: 32 }
