description: Signalised 4-way intersection at 50 km/h with left-turn pockets, protected+permissive lefts, crossings with pedestrians, bicycles and trucks.
routes:
  north_straight:
    edges: [n_approach, n_in, s_out, s_exit]
    depart: 120.0
    description: From the north straight through to the south (2 through lanes, pedestrians on the crossings).
  north_left:
    edges: [n_approach, n_in, e_out, e_exit]
    depart: 120.0
    description: From the north turning left to the east via the dedicated left-turn pocket (protected then permissive phase).
  north_right:
    edges: [n_approach, n_in, w_out, w_exit]
    depart: 120.0
    description: From the north turning right to the west, yielding to pedestrians on the west crossing.
  east_straight:
    edges: [e_approach, e_in, w_out, w_exit]
    depart: 150.0
    description: From the east (minor axis) straight through to the west.
  south_left:
    edges: [s_approach, s_in, w_out, w_exit]
    depart: 180.0
    description: From the south turning left to the west via the left-turn pocket.
