%YAML:1.0
---
# The right arm with a hand: a flat ellipsoid from the wrist to the fingertips.
name: right_arm_hand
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
  - name: hand
    parent: forearm
    joint: wrist
    end: fingertips
    length: 0.18
    mesh: { primitive: ellipsoid, radius_proximal: 0.045, radius_distal: 0.018, segments: 48, rings: 32 }
