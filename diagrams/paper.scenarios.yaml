# Named scenarios of the paper's experiments (Natarajan, Vogt, Kirchner, section 5).
# Load one with `drake-srs simulate --scenario NAME`; list them with `drake-srs scenarios`.
# Units: metres, seconds, radians. W is the robot base. Every key is optional: a scenario
# starts from the defaults of drake_srs/scenario.py. `obstacles` is a list of moving objects
# (sphere, capsule, box) and `static` a list of boxes (name, position_m, rpy_rad, size_m).

fig7_from_right:
  description: >-
    Fig. 7: a hand (sphere, r = 6 cm) approaches the elbow from its right (-y) while the flange
    holds its pose; the elbow moves left along the redundancy circle.
  duration_s: 4.0
  task:
    waypoints:
      - {time_s: 0.0, position_m: [0.6, 0.0, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
    psi_nominal_rad: 0.0
  obstacles:
    - name: hand
      shape: sphere
      radius_m: 0.06
      waypoints:
        - {time_s: 0.0, position_m: [0.25, -0.75, 0.69]}
        - {time_s: 0.5, position_m: [0.25, -0.75, 0.69]}
        - {time_s: 2.0, position_m: [0.25, -0.10, 0.69]}
        - {time_s: 3.0, position_m: [0.25, -0.10, 0.69]}
        - {time_s: 4.0, position_m: [0.25, -0.75, 0.69]}
  camera:
    position_m: [1.6, -1.6, 1.3]
    look_at_m: [0.3, -0.1, 0.55]

fig8_from_left:
  description: >-
    Fig. 8: the same hand approaches the elbow from its left (+y); the elbow moves right.
  duration_s: 4.0
  task:
    waypoints:
      - {time_s: 0.0, position_m: [0.6, 0.0, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
    psi_nominal_rad: 0.0
  obstacles:
    - name: hand
      shape: sphere
      radius_m: 0.06
      waypoints:
        - {time_s: 0.0, position_m: [0.25, 0.75, 0.69]}
        - {time_s: 0.5, position_m: [0.25, 0.75, 0.69]}
        - {time_s: 2.0, position_m: [0.25, 0.10, 0.69]}
        - {time_s: 3.0, position_m: [0.25, 0.10, 0.69]}
        - {time_s: 4.0, position_m: [0.25, 0.75, 0.69]}
  camera:
    position_m: [1.6, 1.6, 1.3]
    look_at_m: [0.3, 0.1, 0.55]

line_with_crossing_forearm:
  description: >-
    The flange moves 40 cm along a line (minimum-jerk timing) while a forearm (capsule,
    r = 5 cm, 30 cm long) comes from the right across the line the elbow travels.
  duration_s: 5.0
  task:
    waypoints:
      - {time_s: 0.0, position_m: [0.6, -0.2, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
      - {time_s: 0.5, position_m: [0.6, -0.2, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
      - {time_s: 4.5, position_m: [0.6, 0.2, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
  obstacles:
    - name: forearm
      shape: capsule
      radius_m: 0.05
      length_m: 0.3
      waypoints:
        - {time_s: 0.0, position_m: [0.25, -0.8, 0.75]}
        - {time_s: 1.0, position_m: [0.25, -0.8, 0.75]}
        - {time_s: 3.0, position_m: [0.25, 0.0, 0.75]}
        - {time_s: 5.0, position_m: [0.25, -0.8, 0.75]}
  camera:
    position_m: [1.6, -1.6, 1.3]
    look_at_m: [0.3, -0.1, 0.55]

fig7_slow_camera:
  description: >-
    Fig. 7 with the paper's slow camera module: a frame every 100 ms (the paper measured
    89-1200 ms a cycle) plus 50 ms of transport latency, so an obstacle reaches the robot
    module 150-250 ms after it was seen; the hand comes at 0.14 m/s (Fig. 7's: 0.43 m/s).
  duration_s: 7.0
  rates:
    camera_period_s: 0.1
    camera_latency_s: 0.05
  task:
    waypoints:
      - {time_s: 0.0, position_m: [0.6, 0.0, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
  obstacles:
    - name: hand
      shape: sphere
      radius_m: 0.06
      waypoints:
        - {time_s: 0.0, position_m: [0.25, -0.75, 0.69]}
        - {time_s: 0.5, position_m: [0.25, -0.75, 0.69]}
        - {time_s: 5.0, position_m: [0.25, -0.10, 0.69]}
        - {time_s: 6.0, position_m: [0.25, -0.10, 0.69]}
        - {time_s: 7.0, position_m: [0.25, -0.75, 0.69]}
  camera:
    position_m: [1.6, -1.6, 1.3]
    look_at_m: [0.3, -0.1, 0.55]
