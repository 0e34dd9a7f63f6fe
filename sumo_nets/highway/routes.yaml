description: Eastbound 3-lane motorway at 120 km/h (2.3 km) with an on-ramp merging over a 250 m acceleration lane, an off-ramp with a deceleration lane, and trucks at 90 km/h.
routes:
  mainline:
    edges: [hw_in, hw_merge, hw_mid, hw_diverge, hw_out]
    depart: 90.0
    description: Mainline through, past the on-ramp merge (cut-ins from the acceleration lane) and the off-ramp diverge.
  onramp_merge:
    edges: [on_ramp, hw_merge, hw_mid, hw_diverge, hw_out]
    depart: 90.0
    description: Enter via the 80 km/h on-ramp, merge from the acceleration lane into 120 km/h traffic, continue to the end.
  mainline_exit:
    edges: [hw_in, hw_merge, hw_mid, hw_diverge, off_ramp]
    depart: 120.0
    description: Mainline, then move to the right and leave via the deceleration lane onto the off-ramp.
