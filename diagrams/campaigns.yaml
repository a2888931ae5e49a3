# Campaigns: distributions of randomized trials over a base scenario (drake_srs/campaign.py says
# what every key means; every key is optional). Run one with
#   drake-srs evaluate --campaign NAME [--trials N] [--workers K] [--out DIR]
# Each trial runs with avoidance, blind (the same trial without it) and through the oracle.
# Ranges are [low, high]; azimuths are lists of ranges (degrees about W's z, 0 = from +x).

elbow_sides:
  description: >-
    The paper's Figs 7 and 8 randomized: a hand (a sphere, r = 5-7 cm) comes at the elbow from
    its right or its left, within 15 degrees of horizontal, at the paper's speeds (0.1-0.5 m/s),
    holds, and leaves; the flange holds a pose near Fig. 7's; the camera looks from the
    approach's side, as in the paper, with up to 50 ms of latency.
  base: fig7_from_right
  trials: 500
  seed: 7
  duration_s: 4.0
  approach:
    links: [elbow]
    azimuth_deg: [[-110.0, -70.0], [70.0, 110.0]]
    elevation_deg: [-15.0, 15.0]
    speed_m_s: [0.1, 0.5]
    arrive_s: [1.5, 2.2]
    hold_s: [0.5, 1.0]
    start_distance_m: [0.55, 0.75]
    gap_m: [-0.02, 0.06]
  objects:
    count: [1, 1]
    shapes: [sphere]
    radius_m: [0.05, 0.07]
  task:
    line_probability: 0.0
    position_low_m: [0.55, -0.05, 0.25]
    position_high_m: [0.65, 0.05, 0.35]
    yaw_deg: [-10.0, 10.0]
  camera:
    relative_to_approach: true
    azimuth_deg: [[-55.0, -35.0], [35.0, 55.0]]
    distance_m: [1.8, 2.2]
    height_m: [1.1, 1.5]
    look_at_m: [0.3, 0.0, 0.55]
    latency_s: [0.0, 0.05]

whole_arm:
  description: >-
    Every link from every direction that does not come through the floor, up to 1.5 m/s (ISO
    13855 assumes 1.6 m/s for a hand): one or two objects (a hand, a forearm, a box), a table
    under the arm in 30 % of the trials, the flange held or moving along a line, the camera
    anywhere on a circle in front of and beside the arm.
  base: fig7_from_right
  trials: 500
  seed: 11
  duration_s: 4.0
  approach:
    links: [upper_arm, elbow, forearm, wrist, hand]
    azimuth_deg: [[-180.0, 180.0]]
    elevation_deg: [-90.0, 90.0]
    speed_m_s: [0.1, 1.5]
    arrive_s: [1.0, 2.5]
    hold_s: [0.2, 1.0]
    start_distance_m: [0.5, 0.8]
    gap_m: [-0.05, 0.10]
  objects:
    count: [1, 2]
    shapes: [sphere, capsule, box]
    radius_m: [0.04, 0.08]
    length_m: [0.2, 0.35]
    box_side_m: [0.06, 0.2]
    table_probability: 0.3
  task:
    line_probability: 0.5
    position_low_m: [0.45, -0.25, 0.2]
    position_high_m: [0.7, 0.25, 0.45]
    yaw_deg: [-30.0, 30.0]
    tilt_deg: [-15.0, 15.0]
    line_length_m: [0.2, 0.4]
  camera:
    azimuth_deg: [[-150.0, 150.0]]
    distance_m: [2.0, 2.4]
    height_m: [1.2, 1.6]
    look_at_m: [0.3, 0.0, 0.55]
    latency_s: [0.0, 0.05]
