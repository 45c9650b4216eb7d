# MMM reference model: MotionDB's own definition of the Master Motor Map human body model.
#
# Units and frames
# - Normalised to a body height of 1 m and a body mass of 1 kg: every length below is a fraction of
#   body height (metres at H = 1 m), every mass a fraction of body mass. `motiondb.body.model.scale` turns
#   them into metres and kilograms for a subject.
# - Model frame (MMM convention): +x to the subject's right, +y forward, +z up; neutral pose is
#   upright standing, arms hanging, all joint angles zero, soles on the floor plane z = 0 when the
#   root (pelvis, midpoint of the hip-joint centres) is at z = 0.530 H.
# - Root: 6 DoF, position (x, y, z) then orientation as roll-pitch-yaw with R = Rz(yaw)·Ry(pitch)·Rx(roll)
#   (the convention of MMM's RootRotation).
# - Each segment is moved by its `joints`, applied in the listed order (parent to child), each a
#   rotation about `axis` in the frame left by the previous one; `origin` (and the optional pre-joint
#   `rotation`, row-major) place the first joint in the parent segment's frame. A segment's frame is
#   the frame after its last joint; `com`, marker offsets and children's origins are given in it.
# - Joint limits in degrees (box constraints of inverse kinematics).
#
# Figures
# - Joint names, axes, rotation order, limits, joint offsets, segment masses and centres of mass are
#   those of the MMM model distributed with MMMTools (Winter model, normalised; its offsets in mm
#   are per-mille of body height), re-expressed in the frames above. Hand joint locations relative
#   to the wrist are the MMMTools figures (fractions of body height); the seed paper's Table II gives
#   the same kind of table.
# - Inertia: radii of gyration (`gyration`: about the segment's sagittal x, transverse y and
#   longitudinal axis, as fractions of `gyration_length`, default `length`) from de Leva (1996,
#   male), applied to the MMM masses. The trunk radii refer to de Leva's trunk segments, whose
#   lengths differ from MMM's joint spacing: `gyration_length` gives them (lower trunk 0.084,
#   middle 0.124, upper 0.098 of height);
#   the neck uses the head's radii, the clavicle a slender rod. `motiondb.body.model.scale` recomputes
#   I = m (r·L)² for the subject, with the parallel-axis theorem where needed.
# - Hand mass (de Leva: hand including fingers) is lumped in the palm, foot mass in the hindfoot;
#   phalanges, midfoot, toes and eyes carry no mass. Mass fractions sum to 1.
# - Lengths of terminal segments (head, hand, distal phalanges, hindfoot, toes, eyes), which have no
#   child joint to measure to, are MotionDB's estimates: head BUN to vertex 0.130 (MMM), hand wrist
#   to middle fingertip 0.108 (MMM), distal phalanges from the MMMTools finger chain (hand length
#   minus the middle finger's proximal joints) scaled per finger, foot heel to toe tip 0.152.
#
# DoF: 6 (root) + 52 (body) + 2 × 23 (hands) = 104, as in the seed paper. The MMMTools copy has
# 100 DoF; deviations, following the paper:
# - LSCx / RSCx removed: the MMMTools copy has them with limits [0, 0] (a locked axis); the paper's
#   shoulder girdle has two DoF (SCz, SCy).                                            (-2 DoF)
# - LEyeX, LEyeZ, REyeX, REyeZ added: the MMMTools copy places the eyes (MidHead + eye segments) but
#   gives them no joint; the paper's body DoF include the eyes (elevation about x, azimuth about z;
#   limits are typical ranges of eye rotation).                                       (+4 DoF)
# - LeftFingerJoint12x / RightFingerJoint12x added: thumb MCP abduction, so that the thumb has the
#   paper's 5 DoF (CMC 2, MCP 2, IP 1); the MMMTools thumb MCP has flexion only.        (+2 DoF)
# - Marker offsets on the segment containing the MMMTools node they hang on are unchanged; nothing
#   else differs (100 - 2 + 4 + 2 = 104).
#
# Segments: 59 rigid bodies, of which 57 are scalable segments with lengths (5 trunk/head, 2 × 4 arm,
# 2 × 5 leg, 2 × 17 hand) and 2 are the eyes. The figure 55 quoted for the MMM model does not break
# down uniquely; ours follows from giving every DoF group its own body (the ring and little
# metacarpals carry the CMC DoF of the paper's 5-DoF ring and little fingers, the midfoot the LMrot DoF).
#
# Virtual markers are in markersets/*.yaml (segment + offset in the segment's frame, × body height).

name: mmm
version: 1
reference: {height_m: 1.0, mass_kg: 1.0}
floor_to_root: 0.530

# Named subsets of joints by name prefix ("*" = all); the root is not part of any set (inverse
# kinematics always fits the root pose).
joint_sets:
  full: {include: ["*"]}
  body: {include: ["*"], exclude: [LeftFinger, RightFinger]}
  markers: {include: ["*"], exclude: [LeftFinger, RightFinger, LEye, REye]}
  spine: {include: [BP, BT, BLN, BUN]}
  legs: {include: [LH, LK, LA, LM, LF, RH, RK, RA, RM, RF]}
  arms: {include: [LSC, LS, LE, LW, RSC, RS, RE, RW], exclude: [LEye, REye]}
  hands: {include: [LeftFinger, RightFinger]}

segments:
  - name: pelvis
    description: pelvis, moved by the root (6-DoF free floating)
    joints: []
    length: 0.04
    gyration_length: 0.084
    long_axis: z
    mass: 0.11
    com: [0, 0, 0.0042]
    gyration: [0.615, 0.551, 0.587]
  - name: abdomen
    description: lower torso (lumbar spine), joint BP
    parent: pelvis
    origin: [0, 0, 0.04]
    joints:
      - {name: BPx, axis: [1, 0, 0], limits_deg: [-50, 35]}
      - {name: BPz, axis: [0, 0, 1], limits_deg: [-45, 45]}
      - {name: BPy, axis: [0, 1, 0], limits_deg: [-20, 20]}
    length: 0.06
    gyration_length: 0.124
    long_axis: z
    mass: 0.1
    com: [0, 0, 0.0264]
    gyration: [0.482, 0.383, 0.468]
  - name: thorax
    description: upper torso (thorax), joint BT
    parent: abdomen
    origin: [0, 0, 0.06]
    joints:
      - {name: BTx, axis: [1, 0, 0], limits_deg: [-35, 27]}
      - {name: BTz, axis: [0, 0, 1], limits_deg: [-36, 36]}
      - {name: BTy, axis: [0, 1, 0], limits_deg: [-20, 20]}
    length: 0.21
    gyration_length: 0.098
    long_axis: z
    mass: 0.17
    com: [0, 0, 0.15416]
    gyration: [0.716, 0.454, 0.659]
  - name: neck
    description: neck, joint BLN (lower neck)
    parent: thorax
    origin: [0, 0, 0.21]
    joints:
      - {name: BLNx, axis: [1, 0, 0], limits_deg: [-45, 15]}
      - {name: BLNz, axis: [0, 0, 1], limits_deg: [-15, 15]}
      - {name: BLNy, axis: [0, 1, 0], limits_deg: [-20, 20]}
    length: 0.03
    long_axis: z
    mass: 0.024
    com: [0, 0, 0.015]
    gyration: [0.362, 0.376, 0.312]
  - name: head
    description: head, joint BUN (upper neck)
    parent: neck
    origin: [0, 0, 0.03]
    joints:
      - {name: BUNx, axis: [1, 0, 0], limits_deg: [-20, 30]}
      - {name: BUNz, axis: [0, 0, 1], limits_deg: [-20, 20]}
      - {name: BUNy, axis: [0, 1, 0], limits_deg: [-15, 15]}
    length: 0.13
    long_axis: z
    mass: 0.07
    com: [0, 0, 0.065]
    gyration: [0.362, 0.376, 0.312]
  - name: l_eye
    description: eye ball (added DoF)
    parent: head
    origin: [-0.015, 0.03, 0.066]
    joints:
      - {name: LEyeX, axis: [1, 0, 0], limits_deg: [-30, 25], added: true}
      - {name: LEyeZ, axis: [0, 0, 1], limits_deg: [-35, 35], added: true}
    length: 0.012
    long_axis: y
    mass: 0
  - name: r_eye
    description: eye ball (added DoF)
    parent: head
    origin: [0.015, 0.03, 0.066]
    joints:
      - {name: REyeX, axis: [1, 0, 0], limits_deg: [-30, 25], added: true}
      - {name: REyeZ, axis: [0, 0, 1], limits_deg: [-35, 35], added: true}
    length: 0.012
    long_axis: y
    mass: 0
  - name: l_clavicle
    description: shoulder girdle, joint SC
    parent: thorax
    origin: [-0.087, 0, 0.188]
    joints:
      - {name: LSCz, axis: [0, 0, 1], limits_deg: [-20, 20]}
      - {name: LSCy, axis: [0, 1, 0], limits_deg: [-20, 20]}
    length: 0.023
    long_axis: x
    mass: 0.021
    com: [-0.013, 0, 0]
    gyration: [0.289, 0.289, 0.1]
  - name: l_upper_arm
    description: upper arm, joint S (shoulder)
    parent: l_clavicle
    origin: [-0.023, 0, 0]
    joints:
      - {name: LSx, axis: [1, 0, 0], limits_deg: [-70, 190]}
      - {name: LSz, axis: [0, 0, 1], limits_deg: [-70, 60]}
      - {name: LSy, axis: [0, 1, 0], limits_deg: [0, 160]}
    length: 0.188
    long_axis: z
    mass: 0.027
    com: [0, 0, -0.082]
    gyration: [0.285, 0.269, 0.158]
  - name: l_forearm
    description: forearm, joint E (elbow)
    parent: l_upper_arm
    origin: [0, 0, -0.188]
    joints:
      - {name: LEx, axis: [1, 0, 0], limits_deg: [0, 160]}
      - {name: LEz, axis: [0, 0, 1], limits_deg: [-90, 90]}
    length: 0.145
    long_axis: z
    mass: 0.016
    com: [0, 0, -0.0624]
    gyration: [0.276, 0.265, 0.121]
  - name: l_hand
    description: hand (palm), joint W (wrist); length wrist to middle fingertip
    parent: l_forearm
    origin: [0, 0, -0.145]
    joints:
      - {name: LWx, axis: [1, 0, 0], limits_deg: [-30, 20]}
      - {name: LWy, axis: [0, 1, 0], limits_deg: [-70, 90]}
    length: 0.108
    long_axis: z
    mass: 0.006
    com: [0, 0, -0.0546]
    gyration: [0.628, 0.513, 0.401]
  - name: l_thumb_metacarpal
    description: thumb CMC (2 DoF)
    parent: l_hand
    origin: [0, 0.010584, -0.007884]
    rotation: [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]
    joints:
      - {name: LeftFingerJoint11z, axis: [0, 0, 1], limits_deg: [0, 90]}
      - {name: LeftFingerJoint11y, axis: [1, 0, 0], limits_deg: [-45, 45]}
    length: 0.021168
    long_axis: z
    mass: 0
  - name: l_thumb_proximal
    description: thumb MCP (2 DoF; abduction added)
    parent: l_thumb_metacarpal
    origin: [0, 0, 0.021168]
    joints:
      - {name: LeftFingerJoint12x, axis: [0, 1, 0], limits_deg: [-15, 15], added: true}
      - {name: LeftFingerJoint12y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.017064
    long_axis: z
    mass: 0
  - name: l_thumb_distal
    description: thumb IP
    parent: l_thumb_proximal
    origin: [0, 0, 0.017064]
    joints:
      - {name: LeftFingerJoint13y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.013
    long_axis: z
    mass: 0
  - name: l_index_proximal
    description: index MCP (2 DoF)
    parent: l_hand
    origin: [0, 0.013554, -0.048276]
    rotation: [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]
    joints:
      - {name: LeftFingerJoint21x, axis: [0, 1, 0], limits_deg: [-45, 45]}
      - {name: LeftFingerJoint21y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.02646
    long_axis: z
    mass: 0
  - name: l_index_middle
    description: index PIP
    parent: l_index_proximal
    origin: [0, 0, 0.02646]
    joints:
      - {name: LeftFingerJoint22y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.015444
    long_axis: z
    mass: 0
  - name: l_index_distal
    description: index DIP
    parent: l_index_middle
    origin: [0, 0, 0.015444]
    joints:
      - {name: LeftFingerJoint23y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.012
    long_axis: z
    mass: 0
  - name: l_middle_proximal
    description: middle MCP (2 DoF)
    parent: l_hand
    origin: [0, 0, -0.048168]
    rotation: [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]
    joints:
      - {name: LeftFingerJoint31x, axis: [0, 1, 0], limits_deg: [-45, 45]}
      - {name: LeftFingerJoint31y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.028728
    long_axis: z
    mass: 0
  - name: l_middle_middle
    description: middle PIP
    parent: l_middle_proximal
    origin: [0, 0, 0.028728]
    joints:
      - {name: LeftFingerJoint32y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.01836
    long_axis: z
    mass: 0
  - name: l_middle_distal
    description: middle DIP
    parent: l_middle_middle
    origin: [0, 0, 0.01836]
    joints:
      - {name: LeftFingerJoint33y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.0127
    long_axis: z
    mass: 0
  - name: l_ring_metacarpal
    description: ring CMC
    parent: l_hand
    origin: [0, -0.00625, -0.00875]
    rotation: [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]
    joints:
      - {name: LeftFingerJoint40y, axis: [1, 0, 0], limits_deg: [0, 5]}
    length: 0.035759
    long_axis: z
    mass: 0
  - name: l_ring_proximal
    description: ring MCP (2 DoF)
    parent: l_ring_metacarpal
    origin: [0.0049, 0, 0.035422]
    joints:
      - {name: LeftFingerJoint41x, axis: [0, 1, 0], limits_deg: [-45, 45]}
      - {name: LeftFingerJoint41y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.026352
    long_axis: z
    mass: 0
  - name: l_ring_middle
    description: ring PIP
    parent: l_ring_proximal
    origin: [0, 0, 0.026352]
    joints:
      - {name: LeftFingerJoint42y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.01782
    long_axis: z
    mass: 0
  - name: l_ring_distal
    description: ring DIP
    parent: l_ring_middle
    origin: [0, 0, 0.01782]
    joints:
      - {name: LeftFingerJoint43y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.012
    long_axis: z
    mass: 0
  - name: l_little_metacarpal
    description: little CMC
    parent: l_hand
    origin: [0, -0.01288, -0.00977]
    rotation: [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]
    joints:
      - {name: LeftFingerJoint50y, axis: [1, 0, 0], limits_deg: [0, 10]}
    length: 0.031072
    long_axis: z
    mass: 0
  - name: l_little_proximal
    description: little MCP (2 DoF)
    parent: l_little_metacarpal
    origin: [0.0088, 0, 0.0298]
    joints:
      - {name: LeftFingerJoint51x, axis: [0, 1, 0], limits_deg: [-45, 45]}
      - {name: LeftFingerJoint51y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.022032
    long_axis: z
    mass: 0
  - name: l_little_middle
    description: little PIP
    parent: l_little_proximal
    origin: [0, 0, 0.022032]
    joints:
      - {name: LeftFingerJoint52y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.012636
    long_axis: z
    mass: 0
  - name: l_little_distal
    description: little DIP
    parent: l_little_middle
    origin: [0, 0, 0.012636]
    joints:
      - {name: LeftFingerJoint53y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.0105
    long_axis: z
    mass: 0
  - name: r_clavicle
    description: shoulder girdle, joint SC
    parent: thorax
    origin: [0.087, 0, 0.188]
    joints:
      - {name: RSCz, axis: [0, 0, 1], limits_deg: [-20, 20]}
      - {name: RSCy, axis: [0, 1, 0], limits_deg: [-20, 20]}
    length: 0.023
    long_axis: x
    mass: 0.021
    com: [0.013, 0, 0]
    gyration: [0.289, 0.289, 0.1]
  - name: r_upper_arm
    description: upper arm, joint S (shoulder)
    parent: r_clavicle
    origin: [0.023, 0, 0]
    joints:
      - {name: RSx, axis: [1, 0, 0], limits_deg: [-70, 190]}
      - {name: RSz, axis: [0, 0, 1], limits_deg: [-60, 70]}
      - {name: RSy, axis: [0, 1, 0], limits_deg: [-160, 0]}
    length: 0.188
    long_axis: z
    mass: 0.027
    com: [2e-05, 0, -0.082]
    gyration: [0.285, 0.269, 0.158]
  - name: r_forearm
    description: forearm, joint E (elbow)
    parent: r_upper_arm
    origin: [0, 0, -0.188]
    joints:
      - {name: REx, axis: [1, 0, 0], limits_deg: [0, 160]}
      - {name: REz, axis: [0, 0, 1], limits_deg: [-90, 90]}
    length: 0.145
    long_axis: z
    mass: 0.016
    com: [2e-05, 0, -0.0624]
    gyration: [0.276, 0.265, 0.121]
  - name: r_hand
    description: hand (palm), joint W (wrist); length wrist to middle fingertip
    parent: r_forearm
    origin: [0, 0, -0.145]
    joints:
      - {name: RWx, axis: [1, 0, 0], limits_deg: [-30, 20]}
      - {name: RWy, axis: [0, 1, 0], limits_deg: [-90, 70]}
    length: 0.108
    long_axis: z
    mass: 0.006
    com: [2e-05, 0, -0.0546]
    gyration: [0.628, 0.513, 0.401]
  - name: r_thumb_metacarpal
    description: thumb CMC (2 DoF)
    parent: r_hand
    origin: [0, 0.010584, -0.007884]
    joints:
      - {name: RightFingerJoint11z, axis: [0, 0, 1], limits_deg: [0, 90]}
      - {name: RightFingerJoint11y, axis: [1, 0, 0], limits_deg: [-45, 45]}
    length: 0.021168
    long_axis: z
    mass: 0
  - name: r_thumb_proximal
    description: thumb MCP (2 DoF; abduction added)
    parent: r_thumb_metacarpal
    origin: [0, 0, 0.021168]
    joints:
      - {name: RightFingerJoint12x, axis: [0, 1, 0], limits_deg: [-15, 15], added: true}
      - {name: RightFingerJoint12y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.017064
    long_axis: z
    mass: 0
  - name: r_thumb_distal
    description: thumb IP
    parent: r_thumb_proximal
    origin: [0, 0, 0.017064]
    joints:
      - {name: RightFingerJoint13y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.013
    long_axis: z
    mass: 0
  - name: r_index_proximal
    description: index MCP (2 DoF)
    parent: r_hand
    origin: [0, 0.013554, -0.0483]
    rotation: [[0, 1, 0], [1, 0, 0], [0, 0, -1]]
    joints:
      - {name: RightFingerJoint21x, axis: [0, 1, 0], limits_deg: [-45, 45]}
      - {name: RightFingerJoint21y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.02646
    long_axis: z
    mass: 0
  - name: r_index_middle
    description: index PIP
    parent: r_index_proximal
    origin: [0, 0, 0.02646]
    joints:
      - {name: RightFingerJoint22y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.015444
    long_axis: z
    mass: 0
  - name: r_index_distal
    description: index DIP
    parent: r_index_middle
    origin: [0, 0, 0.015444]
    joints:
      - {name: RightFingerJoint23y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.012
    long_axis: z
    mass: 0
  - name: r_middle_proximal
    description: middle MCP (2 DoF)
    parent: r_hand
    origin: [0, 0, -0.048168]
    rotation: [[0, 1, 0], [1, 0, 0], [0, 0, -1]]
    joints:
      - {name: RightFingerJoint31x, axis: [0, 1, 0], limits_deg: [-45, 45]}
      - {name: RightFingerJoint31y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.028728
    long_axis: z
    mass: 0
  - name: r_middle_middle
    description: middle PIP
    parent: r_middle_proximal
    origin: [0, 0, 0.028728]
    joints:
      - {name: RightFingerJoint32y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.01836
    long_axis: z
    mass: 0
  - name: r_middle_distal
    description: middle DIP
    parent: r_middle_middle
    origin: [0, 0, 0.01836]
    joints:
      - {name: RightFingerJoint33y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.0127
    long_axis: z
    mass: 0
  - name: r_ring_metacarpal
    description: ring CMC
    parent: r_hand
    origin: [0, -0.00625, -0.00875]
    rotation: [[0, 1, 0], [1, 0, 0], [0, 0, -1]]
    joints:
      - {name: RightFingerJoint40y, axis: [1, 0, 0], limits_deg: [0, 5]}
    length: 0.035759
    long_axis: z
    mass: 0
  - name: r_ring_proximal
    description: ring MCP (2 DoF)
    parent: r_ring_metacarpal
    origin: [-0.0049, 0, 0.035422]
    joints:
      - {name: RightFingerJoint41x, axis: [0, 1, 0], limits_deg: [-45, 45]}
      - {name: RightFingerJoint41y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.026352
    long_axis: z
    mass: 0
  - name: r_ring_middle
    description: ring PIP
    parent: r_ring_proximal
    origin: [0, 0, 0.026352]
    joints:
      - {name: RightFingerJoint42y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.01782
    long_axis: z
    mass: 0
  - name: r_ring_distal
    description: ring DIP
    parent: r_ring_middle
    origin: [0, 0, 0.01782]
    joints:
      - {name: RightFingerJoint43y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.012
    long_axis: z
    mass: 0
  - name: r_little_metacarpal
    description: little CMC
    parent: r_hand
    origin: [0, -0.01288, -0.00997]
    rotation: [[0, 1, 0], [1, 0, 0], [0, 0, -1]]
    joints:
      - {name: RightFingerJoint50y, axis: [1, 0, 0], limits_deg: [0, 10]}
    length: 0.031055
    long_axis: z
    mass: 0
  - name: r_little_proximal
    description: little MCP (2 DoF)
    parent: r_little_metacarpal
    origin: [-0.008828, 0, 0.029774]
    joints:
      - {name: RightFingerJoint51x, axis: [0, 1, 0], limits_deg: [-45, 45]}
      - {name: RightFingerJoint51y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.022032
    long_axis: z
    mass: 0
  - name: r_little_middle
    description: little PIP
    parent: r_little_proximal
    origin: [0, 0, 0.022032]
    joints:
      - {name: RightFingerJoint52y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.012636
    long_axis: z
    mass: 0
  - name: r_little_distal
    description: little DIP
    parent: r_little_middle
    origin: [0, 0, 0.012636]
    joints:
      - {name: RightFingerJoint53y, axis: [1, 0, 0], limits_deg: [0, 90]}
    length: 0.0105
    long_axis: z
    mass: 0
  - name: l_thigh
    description: thigh, joint H (hip)
    parent: pelvis
    origin: [-0.052, 0, 0]
    joints:
      - {name: LHx, axis: [1, 0, 0], limits_deg: [-50, 95]}
      - {name: LHz, axis: [0, 0, 1], limits_deg: [-45, 45]}
      - {name: LHy, axis: [0, 1, 0], limits_deg: [-20, 65]}
    length: 0.245
    long_axis: z
    mass: 0.14
    com: [0, 0, -0.1234]
    gyration: [0.329, 0.329, 0.149]
  - name: l_shank
    description: shank, joint K (knee)
    parent: l_thigh
    origin: [0, 0, -0.245]
    joints:
      - {name: LKx, axis: [1, 0, 0], limits_deg: [-130, 0]}
    length: 0.246
    long_axis: z
    mass: 0.04
    com: [0, 0, -0.1065]
    gyration: [0.255, 0.249, 0.103]
  - name: l_hindfoot
    description: hindfoot, joint A (ankle); length heel to toe tip
    parent: l_shank
    origin: [0, 0, -0.246]
    joints:
      - {name: LAx, axis: [1, 0, 0], limits_deg: [-40, 30]}
      - {name: LAz, axis: [0, 0, 1], limits_deg: [-30, 30]}
      - {name: LAy, axis: [0, 1, 0], limits_deg: [-20, 20]}
    length: 0.152
    long_axis: y
    mass: 0.013
    com: [0, 0.025225, -0.02]
    gyration: [0.257, 0.245, 0.124]
  - name: l_midfoot
    description: midfoot, joint Mrot (hindfoot to midfoot)
    parent: l_hindfoot
    origin: [0.0006, 0.0238, -0.0187]
    rotation: [[0.987688, 0.151104, -0.040488], [-0.156434, 0.954034, -0.255633], [0, 0.258819, 0.965926]]
    joints:
      - {name: LMrot, axis: [0, 1, 0], limits_deg: [-15, 15]}
    length: 0.056289
    long_axis: y
    mass: 0
  - name: l_toes
    description: toes (hallux), joint F (midfoot to hallux)
    parent: l_midfoot
    origin: [-0.0088, 0.0537, -0.0144]
    rotation: [[0.987688, -0.151104, -0.040488], [0.156434, 0.954034, 0.255633], [0, -0.258819, 0.965926]]
    joints:
      - {name: LFx, axis: [1, 0, 0], limits_deg: [-45, 90]}
    length: 0.03
    long_axis: y
    mass: 0
  - name: r_thigh
    description: thigh, joint H (hip)
    parent: pelvis
    origin: [0.052, 0, 0]
    joints:
      - {name: RHx, axis: [1, 0, 0], limits_deg: [-50, 95]}
      - {name: RHz, axis: [0, 0, 1], limits_deg: [-45, 45]}
      - {name: RHy, axis: [0, 1, 0], limits_deg: [-65, 20]}
    length: 0.245
    long_axis: z
    mass: 0.14
    com: [4.6e-05, 0, -0.1234]
    gyration: [0.329, 0.329, 0.149]
  - name: r_shank
    description: shank, joint K (knee)
    parent: r_thigh
    origin: [0, 0, -0.245]
    joints:
      - {name: RKx, axis: [1, 0, 0], limits_deg: [-130, 0]}
    length: 0.246
    long_axis: z
    mass: 0.04
    com: [0, 0, -0.1065]
    gyration: [0.255, 0.249, 0.103]
  - name: r_hindfoot
    description: hindfoot, joint A (ankle); length heel to toe tip
    parent: r_shank
    origin: [0, 0, -0.246]
    joints:
      - {name: RAx, axis: [1, 0, 0], limits_deg: [-40, 30]}
      - {name: RAz, axis: [0, 0, 1], limits_deg: [-30, 30]}
      - {name: RAy, axis: [0, 1, 0], limits_deg: [-20, 20]}
    length: 0.152
    long_axis: y
    mass: 0.013
    com: [0, 0.025225, -0.02]
    gyration: [0.257, 0.245, 0.124]
  - name: r_midfoot
    description: midfoot, joint Mrot (hindfoot to midfoot)
    parent: r_hindfoot
    origin: [0.0006, 0.0238, -0.0187]
    rotation: [[0.987688, -0.151104, 0.040488], [0.156434, 0.954034, -0.255633], [0, 0.258819, 0.965926]]
    joints:
      - {name: RMrot, axis: [0, 1, 0], limits_deg: [-15, 15]}
    length: 0.056287
    long_axis: y
    mass: 0
  - name: r_toes
    description: toes (hallux), joint F (midfoot to hallux)
    parent: r_midfoot
    origin: [0.0088, 0.0537, -0.014392]
    rotation: [[0.987688, 0.151104, 0.040488], [-0.156434, 0.954034, 0.255633], [0, -0.258819, 0.965926]]
    joints:
      - {name: RFx, axis: [1, 0, 0], limits_deg: [-45, 90]}
    length: 0.03
    long_axis: y
    mass: 0
