# Frozen scenario suite: regenerate with `sumo-drive eval --build-suites` (scores stay comparable only
# while this file is unchanged).
name: smoke
description: "The earliest scenarios of three networks, for CI"
scenarios:
  - {type: high_magnitude_speed, network: highway, route: mainline, seed: 0, start: 93.3}
  - {type: changing_lane, network: roundabout, route: north_exit3, seed: 0, start: 134.3}
  - {type: following_lane_with_lead, network: intersection, route: north_straight, seed: 0, start: 138.3}
