# The route-relative InstructChain prompt with a speed target: compact-route.yaml, and after the final action the
# chain writes the speed the plan reaches in 3 s (`Speed in 3 s: 1.2 m/s`, the speed over the 2.5-3 s step). The
# trajectory keeps to it: the constrained decoders choose each progress step of the first 3 s near the straight
# ramp of speed from the ego's speed now to the target (that step within target_tolerance, those before it within
# ramp_tolerance), and after "keep in place" no more than the ramp down to 0 (agent.instruct.speed_target); so the
# decision the chain writes is the one the trajectory carries out.
rules:
  speed_limit_fraction: 0.98    # the highest fraction of the posted limit the ego may drive at (2 % below it:
                                # a 0.1 m step of progress per 0.5 s is 0.2 m/s, so a plan at the limit rounds above it)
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
  max_offset: 8.0               # m: the parser rejects an offset farther than this from the route path's centre
  signal_soon: 3.0              # s: a light switching within this is about to end (step 3)
  max_signal_time: 60.0         # s: the time to the next switch is capped here in the input
  limit_decel: 1.0              # m/s^2: a lower limit ahead "needs braking" once this deceleration is needed
  limit_range: 80.0             # m: speed-limit changes (and the lane's end) farther ahead are not shown
  crossing_range: 60.0          # m: pedestrian crossings farther ahead are not shown
  crossing_margin: 1.5          # m: a pedestrian this close to a crossing's surface is at it
  cyclist_margin: 1.5           # m beside the lane's edge within which a cyclist is shown
  cyclist_range: 40.0           # m along the route (behind or ahead) within which cyclists are shown
  target_tolerance: 0.15        # m: the 2.5-3 s step's progress may stray this far from the target's
  ramp_tolerance: 0.5           # m: a step before it may stray this far from the ramp from the ego's speed to it

objects:
  max_count: 6                  # nearest objects (by centre distance) rendered in the input
  radius: 40.0                  # m
  centerline_points: 6          # points of the current lane centreline (first 50 m, equally spaced)
  boundary_points: 3            # points of each nearby lane boundary (its first 50 m)
  max_boundaries: 3

# decimals of each kind of number (plain Python floats, no exponent, "-0.0" printed as "0.0")
precision:
  position: 1                   # m: box corners, poses, lane points, predictions
  yaw: 2                        # rad
  speed: 1                      # m/s: velocities, speed limit
  accel: 1                      # m/s^2
  distance: 1                   # m: stop line, collision distances
  trajectory_position: 1        # m: the 16 output steps
  trajectory_yaw: 2             # rad

trajectory_format: route
# the decoders' choice of the chain's speed target: the median of the model's distribution over the speeds
# (steadier from one plan to the next than the likeliest one where the model hesitates between stopping and going on)
target_choice: median

template: |-
  ### Instruction:
  {instruction}

  ### Input:
  {input}

  ### Response:
  {output}

system: |-
  You plan the motion of an autonomous car. Ego frame: origin at the ego's centre, +x forward, +y left, yaw counter-clockwise, radians; metres, seconds, m/s. Objects: pose [x,y,yaw] and velocity [vx,vy]. Ego history: poses 2.0, 1.5, 1.0 and 0.5 s ago. Lane: the ego's lane along its route, its offset left of the centre, the lanes beside it that follow the route. Leader: the object in the ego's way along its route, gap to it, closing speed, time to contact. Cyclists: metres ahead along the route, metres left of the lane centre.

instructions: |-
  Think in four steps, then plan.
  1. Preliminary action: {preliminary_actions}.
  2. Collisions: objects within {warning_distance} m (caution) or {critical_distance} m (critical) in 1 s.
  3. Traffic light, speed limit ({speed_limit_percent}%), lane lines.
  4. Final action: {final_actions}; then the speed in 3 s.
  Then "Trajectory:" and 16 steps [progress,offset] of 0.5 s: metres along the lane, metres left of its centre.

# The input: one line per item, in this order. Fields in {braces} are filled by the renderer.
input:
  ego: "Ego: speed {speed}, acceleration {accel}"
  history: "History: {poses}"
  previous_plan: "Previous plan: {poses}"
  traffic_light: "Traffic light: {state}, stop line {distance} m ahead, {next} in {time} s"
  no_traffic_light: "Traffic light: none within {range} m"
  speed_limit: "Speed limit: {limit} m/s"
  no_speed_limit: "Speed limit: none"
  limit_ahead: "Next limit: {limit} m/s in {distance} m"
  no_limit_ahead: "Next limit: none within {range} m"
  centerline: "Lane centreline: {points}"
  boundaries: ""
  lane: "Lane: width {width} m, ego {offset} m left, lanes left {left} right {right}, follows the route {length} m"
  objects: "Objects within {radius} m:"
  object: "{category} {index}: pose {pose}, velocity {velocity}"
  no_objects: "Objects: none within {radius} m"
  leader: "Leader: {category} {index}, gap {gap} m, closing {closing} m/s, contact in {ttc} s"
  no_leader: "Leader: none"
  crossing: "Crossing: {distance} m ahead, {count} pedestrians at it"
  no_crossing: "Crossing: none within {range} m"
  cyclists: "Cyclists: {objects}"
  cyclist: "{category} {index} {distance} m ahead {offset} m left"
  no_cyclists: "Cyclists: none"

# The response: one line per chain step (step 3 on three lines, step 4 with its target), then the trajectory.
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
  target: "Speed in 3 s: {speed} m/s"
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
    red_ending: red, turning green, wait at the stop line
    green_ending: green, turning yellow soon, prepare to stop
    unknown: unknown, not applicable
  speed_limit:
    exceeded: exceeded, decelerate
    approaching: approaching, no further acceleration
    safe: safe
    none: none
    lower_ahead: lower limit ahead, decelerate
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
