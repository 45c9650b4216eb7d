# Hand-marked face boxes in the reference videos of ../shared/data/video/ (Pose2Sim's
# Demo_SinglePerson, 1080×1920 px): [x, y, width, height] in pixels of the full frame, on every
# 10th frame, read off 2× enlargements with a 20 px grid (about ±10 px). MotionDB's own
# annotation, used by tests/test_anonymise.py and bench/video.py.
#
# subject: the captured person. The source already pixelates his face (blocks of about 20 px)
#   under a blue swimming cap; the box is that pixelated area (forehead to chin).
# bystander: a person standing still in the background with a surgical mask; forehead to chin.
pose2sim_single_cam01.mp4:
  subject:
    0: [432, 375, 96, 125]
    10: [505, 380, 105, 120]
    20: [577, 430, 95, 105]
    30: [640, 480, 95, 110]
    40: [672, 535, 75, 72]
    50: [680, 560, 90, 90]
    60: [705, 560, 105, 105]
    70: [720, 560, 95, 95]
    80: [720, 515, 80, 100]
    90: [695, 530, 105, 110]
  bystander:
    0: [58, 318, 42, 54]
    10: [58, 318, 42, 54]
    20: [58, 318, 42, 54]
    30: [58, 318, 42, 54]
    40: [58, 318, 42, 54]
    50: [58, 318, 42, 54]
    60: [58, 318, 42, 54]
    70: [58, 318, 42, 54]
    80: [58, 318, 42, 54]
    90: [58, 318, 42, 54]
pose2sim_single_cam02.mp4:
  subject:
    0: [490, 430, 86, 90]
    10: [527, 430, 93, 85]
    20: [565, 450, 95, 95]
    30: [622, 480, 80, 95]
    40: [645, 518, 75, 82]
    50: [675, 535, 67, 95]
    60: [620, 535, 80, 90]
    70: [578, 520, 87, 90]
    80: [488, 475, 92, 70]
    90: [390, 490, 110, 95]
  bystander:
    0: [778, 503, 42, 47]
    10: [778, 503, 42, 47]
    20: [778, 503, 42, 47]
    30: [778, 503, 42, 47]
    40: [778, 503, 42, 47]
    50: [778, 503, 42, 47]
    60: [778, 503, 42, 47]
    70: [778, 503, 42, 47]
    80: [778, 503, 42, 47]
    90: [778, 503, 42, 47]
