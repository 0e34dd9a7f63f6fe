"""Drawing episodes: a network's drawable road geometry read from its .net.xml (net_geometry.py), the top-down
frame of one step (frames.py) and episode animations as GIF or MP4 (animate.py)."""
