description: Priority-controlled 4-arm roundabout (2-lane arms and ring, 50 km/h arms, 30 km/h ring), yield on entry.
routes:
  north_exit2:
    edges: [n_in, r_nw, r_ws, s_out]
    depart: 120.0
    description: Enter from the north, take the 2nd exit (straight on) to the south.
  north_exit3:
    edges: [n_in, r_nw, r_ws, r_se, e_out]
    depart: 120.0
    description: Enter from the north, take the 3rd exit (left) to the east.
  east_exit1:
    edges: [e_in, r_en, n_out]
    depart: 150.0
    description: Enter from the east, take the 1st exit (right) to the north.
  west_exit2:
    edges: [w_in, r_ws, r_se, e_out]
    depart: 150.0
    description: Enter from the west (minor arm), take the 2nd exit (straight on) to the east.
