# KIT whole-body marker set on the MMM reference model (MotionDB's definition).
# Offsets in the segment's frame (see ../mmm.yaml), as fractions of body height. The 53 named markers
# of the KIT database (figures from the MMMTools model, whose marker offsets are per-mille of body
# height). The KIT protocol's three further markers are not named in the available sources and are
# left out.
# Weights: the thigh and shank markers (LTHI, RTHI, LTIP, RTIP) are placed by eye on the soft
# tissue, and on KIT recordings they sit 2-7 cm from the model's placement in the same direction
# for different subjects (under MMMTools' own fits); they are the markers that set hip and knee
# axial rotation, so at full weight such a placement turns the hip instead (RHz 39 deg from
# MMMTools on Pour_...2967, right knee at its limit). At 0.25 the other markers decide it
# (README, Reconstruction: agreement with MMMTools).
name: kit
description: KIT Whole-Body Human Motion Database marker set (53 markers)
markers:
  C7: {segment: thorax, offset: [0, -0.038945, 0.209312]}
  CLAV: {segment: thorax, offset: [-0.000205, 0.051856, 0.193985]}
  L3: {segment: pelvis, offset: [0, -0.05, 0.062278]}
  LAEL: {segment: l_upper_arm, offset: [-0.001545, -0.017482, -0.190206]}
  LANK: {segment: l_hindfoot, offset: [-0.022903, 0, -0.018253]}
  LAOL: {segment: l_upper_arm, offset: [0.012455, -0.0155, -0.189867]}
  LASI: {segment: pelvis, offset: [-0.067772, 0.043981, 0.034995]}
  LBAK: {segment: thorax, offset: [-0.046784, -0.051365, 0.195077]}
  LBHD: {segment: head, offset: [-0.028461, -0.032992, 0.079681]}
  LFHD: {segment: head, offset: [-0.028461, 0.031997, 0.079681]}
  LFRA: {segment: l_forearm, offset: [-0.015441, 0.00093, -0.081458]}
  LHEE: {segment: l_hindfoot, offset: [0.000459, -0.033263, -0.015498]}
  LHIP: {segment: pelvis, offset: [-0.09715, 0, 0]}
  LHPS: {segment: l_hand, offset: [-0.009652, -0.021723, -0.029054]}
  LHTS: {segment: l_hand, offset: [-0.010323, 0.013049, -0.038317]}
  LIFD: {segment: l_hand, offset: [-0.007416, 0.014221, -0.093464]}
  LKNE: {segment: l_thigh, offset: [-0.026788, 0, -0.243418]}
  LMT1: {segment: l_midfoot, offset: [0.017732, 0.051454, -0.01224]}
  LMT5: {segment: l_midfoot, offset: [-0.036207, 0.042477, -0.012736]}
  LPSI: {segment: pelvis, offset: [-0.0275, -0.06, 0.034995]}
  LSHO: {segment: l_clavicle, offset: [-0.034049, -0.001136, 0.006389]}
  LTHI: {segment: l_thigh, offset: [-0.03278, 0, -0.18372], weight: 0.25}
  LTIP: {segment: l_shank, offset: [-0.012833, 0.01892, -0.14216], weight: 0.25}
  LTOE: {segment: l_toes, offset: [0.014186, 0.033744, -0.002442]}
  LUPA: {segment: l_upper_arm, offset: [-0.019869, 0.002644, -0.06147]}
  LWPS: {segment: l_forearm, offset: [-0.002499, -0.015999, -0.144832]}
  LWTS: {segment: l_forearm, offset: [-0.002499, 0.014356, -0.144832]}
  RAEL: {segment: r_upper_arm, offset: [0.00154, -0.017482, -0.190206]}
  RANK: {segment: r_hindfoot, offset: [0.0229, 0, -0.01825]}
  RAOL: {segment: r_upper_arm, offset: [-0.0125, -0.0155, -0.189867]}
  RASI: {segment: pelvis, offset: [0.06777, 0.043981, 0.034995]}
  RBAK: {segment: thorax, offset: [0.026008, -0.060727, 0.139868]}
  RBHD: {segment: head, offset: [0.02846, -0.032992, 0.079681]}
  RFHD: {segment: head, offset: [0.02846, 0.031997, 0.079681]}
  RFRA: {segment: r_forearm, offset: [0.0154, 0.00093, -0.081458]}
  RHEE: {segment: r_hindfoot, offset: [-0.00046, -0.033262, -0.0155]}
  RHIP: {segment: pelvis, offset: [0.09715, 0, 0]}
  RHPS: {segment: r_hand, offset: [0.008677, -0.02221, -0.031334]}
  RHTS: {segment: r_hand, offset: [0.009351, 0.014913, -0.038882]}
  RIFD: {segment: r_hand, offset: [0.007773, 0.013199, -0.092924]}
  RKNE: {segment: r_thigh, offset: [0.026793, 0, -0.243418]}
  RMT1: {segment: r_midfoot, offset: [-0.018913, 0.051635, -0.012288]}
  RMT5: {segment: r_midfoot, offset: [0.035024, 0.042653, -0.012785]}
  RPSI: {segment: pelvis, offset: [0.0275, -0.06, 0.034995]}
  RSHO: {segment: r_clavicle, offset: [0.034048, -0.001136, 0.006389]}
  RTHI: {segment: r_thigh, offset: [0.03981, 0, -0.10454], weight: 0.25}
  RTIP: {segment: r_shank, offset: [0.012831, 0.01851, -0.06813], weight: 0.25}
  RTOE: {segment: r_toes, offset: [-0.015387, 0.033752, -0.002499]}
  RUPA: {segment: r_upper_arm, offset: [0.019867, 0.002644, -0.06147]}
  RWPS: {segment: r_forearm, offset: [0.002313, -0.015999, -0.144832]}
  RWTS: {segment: r_forearm, offset: [0.002313, 0.014356, -0.144832]}
  STRN: {segment: thorax, offset: [-0.000205, 0.060729, 0.107476]}
  T10: {segment: thorax, offset: [0, -0.062519, 0.076234]}
