# Vicon Plug-in Gait full-body marker set (39 markers) on the MMM reference model (MotionDB's
# definition). Offsets in the segment's frame (see ../mmm.yaml) as fractions of body height.
# Derivation: each marker starts at its anatomical counterpart of the KIT set (`source`: the
# wrist bar markers WRA/WRB at KIT's radial/ulnar wrist markers, ELB at the lateral epicondyle
# LAEL, TIB at the shank marker LTIP, FIN at the hand's thumb-side marker). The offsets were then
# fitted with motiondb.body.calibration (offsets only, bounded ±150 mm, regularised toward the
# anatomical start; segment lengths kept at the uniform height scaling) on 25 frames each of two
# subjects in shared/data/c3d/wholebody, and averaged: the complete tennis serve (height estimated
# at 1.75 m) and the Vicon Nexus static trial (1.679 m, from its subject file Test.vsk).
name: plugin_gait
description: Vicon Plug-in Gait full-body marker set (39 markers)
markers:
  C7: {segment: thorax, offset: [-0.004182, -0.054919, 0.213771], source: C7}
  CLAV: {segment: thorax, offset: [0.008878, 0.041265, 0.185938], source: CLAV}
  LANK: {segment: l_hindfoot, offset: [-0.003723, 0.006397, -0.005727], source: LANK}
  LASI: {segment: pelvis, offset: [-0.079806, 0.052035, 0.005306], source: LASI}
  LBHD: {segment: head, offset: [-0.036845, -0.075637, 0.045756], source: LBHD}
  LELB: {segment: l_upper_arm, offset: [-0.014559, -0.007528, -0.146812], source: LAEL}
  LFHD: {segment: head, offset: [-0.040411, 0.002437, 0.084427], source: LFHD}
  LFIN: {segment: l_hand, offset: [-0.013979, 0.0174, -0.040103], source: LHTS}
  LFRM: {segment: l_forearm, offset: [-0.01882, 0.007733, -0.054762], source: LFRA}
  LHEE: {segment: l_hindfoot, offset: [0.025905, -0.026064, -0.039138], source: LHEE}
  LKNE: {segment: l_thigh, offset: [-0.030129, -0.016659, -0.264222], source: LKNE}
  LPSI: {segment: pelvis, offset: [-0.039927, -0.065723, 0.052594], source: LPSI}
  LSHO: {segment: l_clavicle, offset: [-0.007755, 0.003942, 0.025855], source: LSHO}
  LTHI: {segment: l_thigh, offset: [-0.045543, 0.010819, -0.164676], source: LTHI}
  LTIB: {segment: l_shank, offset: [-0.033621, 0.000513, -0.111516], source: LTIP}
  LTOE: {segment: l_toes, offset: [0.0181, 0.027499, -0.008055], source: LTOE}
  LUPA: {segment: l_upper_arm, offset: [-0.011783, -0.011571, -0.091147], source: LUPA}
  LWRA: {segment: l_forearm, offset: [-0.009422, 0.040973, -0.129976], source: LWTS}
  LWRB: {segment: l_forearm, offset: [-0.000744, 0.008753, -0.125034], source: LWPS}
  RANK: {segment: r_hindfoot, offset: [0.056837, 0.009437, -0.003015], source: RANK}
  RASI: {segment: pelvis, offset: [0.077576, 0.055617, 0.022926], source: RASI}
  RBAK: {segment: thorax, offset: [0.052315, -0.075463, 0.136043], source: RBAK}
  RBHD: {segment: head, offset: [0.033463, -0.077592, 0.041486], source: RBHD}
  RELB: {segment: r_upper_arm, offset: [0.003145, -0.008385, -0.150264], source: RAEL}
  RFHD: {segment: head, offset: [0.039891, 0.002549, 0.083103], source: RFHD}
  RFIN: {segment: r_hand, offset: [0.05222, 0.051227, -0.055587], source: RHTS}
  RFRM: {segment: r_forearm, offset: [0.031039, 0.02403, -0.038095], source: RFRA}
  RHEE: {segment: r_hindfoot, offset: [0.024413, -0.03013, -0.022709], source: RHEE}
  RKNE: {segment: r_thigh, offset: [0.054897, 0.007592, -0.253789], source: RKNE}
  RPSI: {segment: pelvis, offset: [0.022979, -0.065161, 0.051801], source: RPSI}
  RSHO: {segment: r_clavicle, offset: [0.001874, -0.028812, 0.022768], source: RSHO}
  RTHI: {segment: r_thigh, offset: [0.064902, 0.03241, -0.105617], source: RTHI}
  RTIB: {segment: r_shank, offset: [0.072388, -0.004753, -0.12101], source: RTIP}
  RTOE: {segment: r_toes, offset: [0.014052, 0.02557, -0.003134], source: RTOE}
  RUPA: {segment: r_upper_arm, offset: [0.008835, -0.017485, -0.090315], source: RUPA}
  RWRA: {segment: r_forearm, offset: [0.033076, 0.062387, -0.102921], source: RWTS}
  RWRB: {segment: r_forearm, offset: [0.029873, 0.026773, -0.114875], source: RWPS}
  STRN: {segment: thorax, offset: [0.010989, 0.091287, 0.098052], source: STRN}
  T10: {segment: thorax, offset: [-0.005857, -0.067301, 0.077267], source: T10}
