description: Signalised 4x4 urban grid (netgenerate), 200 m blocks, 2 lanes per direction at 50 km/h, turning background traffic.
routes:
  west_left_north:
    edges: [left1A1, A1B1, B1C1, C1C2, C2C3, C3top2]
    depart: 150.0
    description: Enter from the west on row 1, straight through A1 and B1, left at C1, straight through C2 and C3 to the north.
  south_right_east:
    edges: [bottom1B0, B0B1, B1B2, B2C2, C2D2, D2right2]
    depart: 150.0
    description: Enter from the south on column B, straight through B0 and B1, right at B2, straight through C2 and D2 to the east.
  zigzag:
    edges: [top3D3, D3D2, D2C2, C2C1, C1B1, B1B0, B0bottom1]
    depart: 180.0
    description: Enter from the north on column D, right at D2, left at C2, right at C1, left at B1 and leave to the south (6 junctions).
