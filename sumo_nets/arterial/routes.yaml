description: 1.45 km arterial with three signalised junctions, 50/30/70/50 km/h speed zones, side-street cross traffic and a stopping bus line.
routes:
  eastbound:
    edges: [w0_j1, j1_j2, j2_j3, j3_e0]
    depart: 150.0
    description: Full corridor west to east through j1, j2, j3 (50, 30 school zone, 70, 50 km/h), past two bus stops.
  westbound:
    edges: [e0_j3, j3_j2, j2_j1, j1_w0]
    depart: 150.0
    description: Full corridor east to west through j3, j2, j1 (50, 70, 30 school zone, 50 km/h), past two bus stops.
  eastbound_turn_north:
    edges: [w0_j1, j1_j2, j2_j2n]
    depart: 200.0
    description: West entry, through j1 and the school zone, permissive left turn at j2 into the north side street.
