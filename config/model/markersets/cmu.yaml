# CMU / HDM05 41-marker set (the Vicon full-body set of the CMU Graphics Lab and HDM05
# databases) on the MMM reference model (MotionDB's definition). Offsets in the segment's frame
# (see ../mmm.yaml) as fractions of body height. Labels as in both files (RBAC, not RBAK; FWT/BWT
# front and back waist; SHN shin; MT5 fifth metatarsal head). Derivation: each marker starts at
# its anatomical counterpart of the KIT set (`source`); the offsets were then fitted with
# motiondb.body.calibration (offsets only, bounded ±150 mm, regularised toward the anatomical start;
# segment lengths kept at the uniform height scaling) on 25 frames each of
# HDM_bd_05-01_01_120.c3d and 135_02.c3d in shared/data/c3d/wholebody (heights estimated at
# 1.80 m) and averaged over the two subjects.
name: cmu
description: CMU / HDM05 41-marker full-body set
markers:
  C7: {segment: thorax, offset: [-0.006001, -0.027833, 0.227057], source: C7}
  CLAV: {segment: thorax, offset: [-0.004364, 0.049731, 0.196532], source: CLAV}
  LANK: {segment: l_hindfoot, offset: [-0.022264, 0.018966, -0.010021], source: LANK}
  LBHD: {segment: head, offset: [-0.033679, -0.06228, 0.058178], source: LBHD}
  LBWT: {segment: pelvis, offset: [-0.024842, -0.046229, 0.049486], source: LPSI}
  LELB: {segment: l_upper_arm, offset: [-0.004715, -0.012145, -0.158539], source: LAEL}
  LFHD: {segment: head, offset: [-0.017395, -0.015944, 0.122455], source: LFHD}
  LFIN: {segment: l_hand, offset: [-0.020124, 0.000458, -0.033456], source: LHTS}
  LFRM: {segment: l_forearm, offset: [-0.008537, -0.013679, -0.049981], source: LFRA}
  LFWT: {segment: pelvis, offset: [-0.061316, 0.042729, 0.007351], source: LASI}
  LHEE: {segment: l_hindfoot, offset: [-0.000107, -0.013567, -0.038089], source: LHEE}
  LKNE: {segment: l_thigh, offset: [-0.035051, -0.019142, -0.262745], source: LKNE}
  LMT5: {segment: l_midfoot, offset: [-0.045538, 0.062987, -0.012758], source: LMT5}
  LSHN: {segment: l_shank, offset: [-0.033795, 0.007625, -0.132978], source: LTIP}
  LSHO: {segment: l_clavicle, offset: [0.000294, -0.008818, 0.031582], source: LSHO}
  LTHI: {segment: l_thigh, offset: [-0.037359, 0.006767, -0.140358], source: LTHI}
  LTOE: {segment: l_toes, offset: [0.000206, 0.044318, 0.003052], source: LTOE}
  LUPA: {segment: l_upper_arm, offset: [-0.011205, -0.008529, -0.077467], source: LUPA}
  LWRA: {segment: l_forearm, offset: [-0.004744, 0.028165, -0.129433], source: LWTS}
  LWRB: {segment: l_forearm, offset: [-0.02454, -0.044245, -0.122524], source: LWPS}
  RANK: {segment: r_hindfoot, offset: [-0.01969, -0.003956, 0.006765], source: RANK}
  RBAC: {segment: thorax, offset: [0.061549, -0.048991, 0.171927], source: RBAK}
  RBHD: {segment: head, offset: [0.021795, -0.07344, 0.034085], source: RBHD}
  RBWT: {segment: pelvis, offset: [0.051378, -0.04107, 0.055342], source: RPSI}
  RELB: {segment: r_upper_arm, offset: [0.000178, 0.024337, -0.140028], source: RAEL}
  RFHD: {segment: head, offset: [0.056031, -0.021173, 0.103057], source: RFHD}
  RFIN: {segment: r_hand, offset: [0.057474, -0.065494, -0.082848], source: RHTS}
  RFRM: {segment: r_forearm, offset: [0.006814, -0.020849, -0.060091], source: RFRA}
  RFWT: {segment: pelvis, offset: [0.080529, 0.055502, 0.015684], source: RASI}
  RHEE: {segment: r_hindfoot, offset: [-0.043291, -0.037619, -0.02119], source: RHEE}
  RKNE: {segment: r_thigh, offset: [0.019916, 0.00774, -0.259184], source: RKNE}
  RMT5: {segment: r_midfoot, offset: [0.008935, 0.036802, 0.001663], source: RMT5}
  RSHN: {segment: r_shank, offset: [0.018818, 0.003084, -0.096263], source: RTIP}
  RSHO: {segment: r_clavicle, offset: [-0.005375, 0.00626, 0.031105], source: RSHO}
  RTHI: {segment: r_thigh, offset: [0.046726, 0.028105, -0.103725], source: RTHI}
  RTOE: {segment: r_toes, offset: [-0.032831, 0.037069, 0.015728], source: RTOE}
  RUPA: {segment: r_upper_arm, offset: [0.007199, 0.015877, -0.058794], source: RUPA}
  RWRA: {segment: r_forearm, offset: [0.054709, -0.015524, -0.156508], source: RWTS}
  RWRB: {segment: r_forearm, offset: [0.058676, -0.084477, -0.123723], source: RWPS}
  STRN: {segment: thorax, offset: [-0.00824, 0.087954, 0.102244], source: STRN}
  T10: {segment: thorax, offset: [-0.002768, -0.052953, 0.091666], source: T10}
