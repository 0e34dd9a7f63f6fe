# The words of the InstructChain prompt: instruction (system description + planning instructions), input layout,
# output layout and the meta-action vocabulary. agent/instruct/ reads this file; nothing here is Python.
#
# `rules` are the numbers behind the instructions. The chain labeller (new data) and the rule planner (its own
# chain and its behaviour) read them, and the instruction text quotes them through {placeholders}, so one edit
# here changes the words, the labels and the driving together. Example: `speed_limit_fraction: 0.9` makes the
# instruction say "never exceed 90% of the speed limit", labels "exceeded" above 90% and caps the rule planner there.

rules:
  speed_limit_fraction: 1.0     # the highest fraction of the posted limit the ego may drive at
  approaching_margin: 0.5       # m/s: within this below the allowed speed the limit is "approaching"
  warning_distance: 3.0         # m: predicted box distance under which an object is listed (caution)
  critical_distance: 1.5        # m: ... and under which it is critical
  collision_horizon: 1.0        # s: ego at constant acceleration, objects at constant velocity
  straight_heading: 0.12        # rad: lane centreline heading change within +- this is "go straight"
  turn_heading: 0.35            # rad: future heading change beyond this is a turn
  u_turn_heading: 2.5           # rad: heading change beyond this is a U-turn (centreline and future)
  lane_change_offset: 1.6       # m: future end this far beside the current lane's route path is a lane change
  keep_in_place_speed: 0.1      # m/s: future mean speed below this is "keep in place"
  accel_threshold: 0.2          # m/s^2: mean acceleration beyond +- this is accelerate / decelerate
  accel_horizon: 3.0            # s of the future over which the acceleration class is judged
  light_range: 100.0            # m: a signal farther than this is reported as none
  max_step: 25.0                # m: the parser rejects a trajectory that moves farther in one 0.5 s step
  max_yaw_step: 1.5             # rad: ... or turns more in one 0.5 s step

objects:
  max_count: 8                  # nearest objects (by centre distance) rendered in the input (about 45 tokens each)
  radius: 40.0                  # m
  centerline_points: 7          # points of the current lane centreline (first 50 m, equally spaced)
  boundary_points: 4             # points of each nearby lane boundary (its first 50 m)
  max_boundaries: 4

# decimals of each kind of number (plain Python floats, no exponent, "-0.0" printed as "0.0")
precision:
  position: 1                   # m: box corners, poses, lane points, predictions
  yaw: 2                        # rad
  speed: 1                      # m/s: velocities, speed limit
  accel: 1                      # m/s^2
  distance: 1                   # m: stop line, collision distances
  trajectory_position: 2        # m: the 16 output poses
  trajectory_yaw: 2             # rad

template: |-
  Below is an instruction that describes a task, paired with an input that provides further context. Write a response that appropriately completes the request.

  ### Instruction:
  {instruction}

  ### Input:
  {input}

  ### Response:
  {output}

system: |-
  You plan the motion of an autonomous car. Ego frame: origin at the centre of the ego's box, +x forward along its heading, +y to its left, yaw counter-clockwise from +x in radians; metres, seconds, m/s, m/s^2.
  Each object (ego, vehicle, truck, bus, bicycle, pedestrian) is a box: its 4 corners [x,y] counter-clockwise from front-left, the pose [x,y,yaw] of its centre, its velocity [vx,vy] and its position [x,y] in 1 s at constant velocity. The ego's pose is [0.0,0.0,0.00]; its history poses are where its centre was 2.0, 1.5, 1.0 and 0.5 s ago.
  The map: the ego's next traffic light with the distance from the ego's front bumper to its stop line, the speed limit, the current lane's centreline ahead and nearby lane boundaries as [x,y] points.
  Objectives: understand the scene, choose an action, and plan a safe, comfortable, lawful trajectory that makes progress along the route.

instructions: |-
  Think in four steps, then plan.
  1. Preliminary action from the current lane's centreline: {preliminary_actions}.
  2. Collision considerations: predict the ego 1 s ahead at constant acceleration and each object at constant velocity; list the objects whose box comes within {warning_distance} m of the ego's box (caution) or within {critical_distance} m (critical), with where they are; avoid every collision.
  3. Traffic: obey the traffic light (green: proceed; yellow: prepare to stop; red: stop at the stop line; unknown: not applicable); never exceed {speed_limit_percent}% of the speed limit (above it: decelerate; within {approaching_margin} m/s under it: no further acceleration); stay within the lane lines unless changing lanes.
  4. Final action: {final_actions}.
  Then write "Trajectory:" and the ego's 16 poses [x,y,yaw] at 0.5, 1.0, ..., 8.0 s as one list.

# The input: one line per item, in this order. Fields in {braces} are filled by the renderer.
input:
  ego: "Ego: box {box}, pose [0.0,0.0,0.00], velocity [{speed},0.0], acceleration {accel}"
  history: "Ego history poses: {poses}"
  previous_plan: "Previous plan: {poses}"
  traffic_light: "Traffic light: {state}, stop line {distance} m ahead"
  no_traffic_light: "Traffic light: none within {range} m"
  speed_limit: "Speed limit: {limit} m/s"
  no_speed_limit: "Speed limit: none"
  centerline: "Current lane centreline: {points}"
  boundaries: "Lane boundaries: {lines}"
  objects: "Objects ({count} nearest within {radius} m):"
  object: "- {category} {index}: box {box}, pose {pose}, velocity {velocity}, in 1 s {prediction}"
  no_objects: "Objects: none within {radius} m"

# The response: one line per chain step (step 3 on three lines), then the trajectory.
output:
  preliminary: "1. Preliminary action: {action}"
  collisions: "2. Collision considerations: {objects}"
  collision_object: "{category} {index} at {where}, {distance} m ({level})"
  collision_separator: "; "
  no_collisions: "none"
  light: "3. Traffic light: {light}"
  speed: "Speed limit: {speed}"
  lane: "Lane lines: {lane}"
  final: "4. Final action: {action}"
  trajectory: "Trajectory:"

vocabulary:
  preliminary:
    straight: go straight
    left: turn left
    right: turn right
    u_turn: make a U-turn
  speed:
    accelerate: accelerate
    keep: keep speed
    decelerate: decelerate
  direction:
    straight: go straight
    left: turn left
    right: turn right
    lane_change_left: change lane to the left
    lane_change_right: change lane to the right
    u_turn: make a U-turn
  keep_in_place: keep in place
  final: "{speed} and {direction}"
  light:
    green: green, proceed
    yellow: yellow, prepare to stop
    red: red, stop at the stop line
    unknown: unknown, not applicable
  speed_limit:
    exceeded: exceeded, decelerate
    approaching: approaching, no further acceleration
    safe: safe
    none: none
  lane:
    inside: within the lane
    left: touching the left line, steer back
    right: touching the right line, steer back
    left_changing: crossing the left line to change lanes
    right_changing: crossing the right line to change lanes
  level:
    caution: caution
    critical: critical
  where: [front, front-left, left, rear-left, rear, rear-right, right, front-right]
  category:
    vehicle: vehicle
    truck: truck
    bus: bus
    bicycle: bicycle
    pedestrian: pedestrian
