# A campaign small and short enough for the tests: half-second trials, a small camera image,
# a hand that arrives at 0.35 s and a flange held near Fig. 7's pose.
tiny:
  description: half-second trials for the tests
  base: fig7_from_right
  base_set: ["camera.width=44", "camera.height=36", "rates.monitor_period_s=0.01"]
  trials: 3
  seed: 5
  duration_s: 0.5
  approach:
    links: [elbow, forearm]
    azimuth_deg: [[-110.0, -70.0], [70.0, 110.0]]
    elevation_deg: [-15.0, 15.0]
    speed_m_s: [0.8, 1.2]
    arrive_s: [0.3, 0.35]
    hold_s: [0.1, 0.1]
    start_distance_m: [0.3, 0.4]
    gap_m: [-0.03, 0.03]
  task:
    position_low_m: [0.58, -0.02, 0.28]
    position_high_m: [0.62, 0.02, 0.32]
  camera:
    relative_to_approach: true
    azimuth_deg: [[-50.0, -40.0], [40.0, 50.0]]
