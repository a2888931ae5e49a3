# A file of your own scenarios: copy it, rename the entries, change what you like.
#
#   drake-srs scenarios --file examples/my.scenarios.yaml           # what is in it
#   drake-srs simulate --scenario examples/my.scenarios.yaml:mine    # FILE:NAME
#   drake-srs simulate --scenario examples/my.scenarios.yaml:mine --set duration_s=2.0
#
# Each top-level key is a scenario's name. Every key inside is optional: what is left out keeps
# its default (the dataclasses of drake_srs/scenario.py, each field documented there). An unknown
# key, a wrong type or a bad value is an error naming the key, the scenario and this file.
# Units: metres, seconds, radians; W is the robot's base frame (z up, the arm's base at the
# origin). Numbers may be written 1e6 or 6e-2; NaN and infinities are refused.

mine:
  description: >-
    A worked example: the flange moves 30 cm along y above a table while a hand (sphere,
    r = 6 cm) comes at the elbow from its right (-y) and goes back; the elbow turns away.
  duration_s: 4.0
  task:
    # The flange's poses (position_m in W, rpy_rad roll-pitch-yaw), minimum-jerk between them;
    # pitch pi points the tool straight down.
    waypoints:
      - {time_s: 0.0, position_m: [0.6, -0.15, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
      - {time_s: 0.5, position_m: [0.6, -0.15, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
      - {time_s: 3.5, position_m: [0.6, 0.15, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
    psi_nominal_rad: 0.0        # the arm angle kept when nothing is near
  obstacles:                    # moving objects: sphere, capsule (radius_m, length_m) or box (size_m)
    - name: hand
      shape: sphere
      radius_m: 0.06
      waypoints:                # moved piecewise linearly between these
        - {time_s: 0.0, position_m: [0.45, -0.75, 0.75]}
        - {time_s: 0.5, position_m: [0.45, -0.75, 0.75]}
        - {time_s: 2.0, position_m: [0.25, -0.05, 0.69]}
        - {time_s: 2.8, position_m: [0.25, -0.05, 0.69]}
        - {time_s: 4.0, position_m: [0.45, -0.75, 0.75]}
  static:                       # boxes that stay put: seen by the camera, measured by the monitor
    - name: table
      position_m: [0.75, 0.0, -0.05]
      rpy_rad: [0.0, 0.0, 0.0]
      size_m: [0.5, 1.0, 0.1]
  camera:                       # where the ToF camera sits and what it looks at
    position_m: [1.6, -1.6, 1.3]
    look_at_m: [0.3, -0.1, 0.55]
  # rates:      {camera_period_s: 0.1, camera_latency_s: 0.05}   # the paper's slow camera
  # controller: {law: paper}                                      # the paper's law (eqs 7-10)
  # faults:     {drop_probability: 0.1}                           # a camera that drops frames

mine_blind:
  description: >-
    The same, without avoidance (the controller never sees the hand): the hand hits the
    elbow (min_clearance_m about -8 cm; mine keeps about 27 cm).
  duration_s: 4.0
  avoidance: false
  task:
    waypoints:
      - {time_s: 0.0, position_m: [0.6, -0.15, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
      - {time_s: 0.5, position_m: [0.6, -0.15, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
      - {time_s: 3.5, position_m: [0.6, 0.15, 0.3], rpy_rad: [0.0, 3.141592653589793, 0.0]}
  obstacles:
    - name: hand
      shape: sphere
      radius_m: 0.06
      waypoints:
        - {time_s: 0.0, position_m: [0.45, -0.75, 0.75]}
        - {time_s: 0.5, position_m: [0.45, -0.75, 0.75]}
        - {time_s: 2.0, position_m: [0.25, -0.05, 0.69]}
        - {time_s: 2.8, position_m: [0.25, -0.05, 0.69]}
        - {time_s: 4.0, position_m: [0.45, -0.75, 0.75]}
  static:
    - name: table
      position_m: [0.75, 0.0, -0.05]
      rpy_rad: [0.0, 0.0, 0.0]
      size_m: [0.5, 1.0, 0.1]
  camera:
    position_m: [1.6, -1.6, 1.3]
    look_at_m: [0.3, -0.1, 0.55]
