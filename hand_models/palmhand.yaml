# palmhand sidecar: what the URDF cannot say. Joint and link names must exist in model_file.
model_file: palmhand.urdf
palm_link: palm
# Tactile layout, in this fixed order (index i is tactile channel i):
# palm, then for thumb, index, middle, ring, little: proximal, middle, distal.
tactile_links:
  - palm
  - thumb_proximal
  - thumb_middle
  - thumb_distal
  - index_proximal
  - index_middle
  - index_distal
  - middle_proximal
  - middle_middle
  - middle_distal
  - ring_proximal
  - ring_middle
  - ring_distal
  - little_proximal
  - little_middle
  - little_distal
# Taxel grids on the collision surfaces of the tactile links (hand_models/tactile_layout.py).
# `palm` applies to palm_link, `phalanx` to every other tactile link. `face` is the link-frame
# direction the sensor faces (+x, -x, +y, -y, +z, -z); `grid` is [rows, columns]: on a box,
# rows along the face's first box axis (cyclic after the normal) and columns along the second;
# on a capsule, rows along its axis (cap to cap) and columns around the half facing `face`.
tactile_layout:
  palm: {grid: [8, 8], face: "+z"}
  phalanx: {grid: [6, 4], face: "+z"}
# Canonical open pre-shape (rad): fingers nearly straight, no spread, thumb opposed and ready to close.
open_pose:
  thumb_cmc_abd: 0.6
  thumb_cmc_flex: 0.0
  thumb_mcp: 0.1
  thumb_ip: 0.1
  index_mcp_abd: 0.0
  index_mcp_flex: 0.1
  index_pip: 0.1
  index_dip: 0.1
  middle_mcp_abd: 0.0
  middle_mcp_flex: 0.1
  middle_pip: 0.1
  middle_dip: 0.1
  ring_mcp_abd: 0.0
  ring_mcp_flex: 0.1
  ring_pip: 0.1
  ring_dip: 0.1
  little_mcp_abd: 0.0
  little_mcp_flex: 0.1
  little_pip: 0.1
  little_dip: 0.1
# Sign of the joint velocity that closes the hand; 0 = held at its value while closing.
closing_direction:
  thumb_cmc_abd: 0
  thumb_cmc_flex: 1
  thumb_mcp: 1
  thumb_ip: 1
  index_mcp_abd: 0
  index_mcp_flex: 1
  index_pip: 1
  index_dip: 1
  middle_mcp_abd: 0
  middle_mcp_flex: 1
  middle_pip: 1
  middle_dip: 1
  ring_mcp_abd: 0
  ring_mcp_flex: 1
  ring_pip: 1
  ring_dip: 1
  little_mcp_abd: 0
  little_mcp_flex: 1
  little_pip: 1
  little_dip: 1
