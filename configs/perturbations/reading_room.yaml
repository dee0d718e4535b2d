# Perturbation space of the built-in reading room (metres, Y up; angles in degrees): the scene
# the library models never train on. Dim, lit only through the window in the x = -2 wall.
kind: perturbation_space
scene: reading_room
hotspots:
  - [0.6, 1.0, 2.3]      # bookshelf
  - [-0.6, 0.6, 0.6]     # chair
  - [-1.95, 1.5, 0.0]    # window
  - [0.0, 0.0, 0.0]      # rug and the sun patch
  - [-1.88, 0.45, 1.5]   # radiator
  - [1.5, 0.9, -1.8]     # lamp on the side table
camera_boxes:
  - {min: [-0.8, 1.1, -2.1], max: [1.6, 1.8, -0.8], weight: 2.0}   # the far end, facing the shelf
  - {min: [0.6, 1.0, -0.6], max: [1.7, 1.7, 1.4]}                  # beside the shelf, facing the window
fov_deg: {min: 45.0, max: 75.0}
roll_deg: {min: -3.0, max: 3.0}
materials:
  floor:
    choices:
      - {family: parquet, color_min: [0.25, 0.15, 0.08], color_max: [0.6, 0.42, 0.25]}
      - {family: diffuse, color_min: [0.2, 0.2, 0.2], color_max: [0.5, 0.45, 0.4], weight: 0.3}
  walls:
    choices:
      - {family: diffuse, color_min: [0.4, 0.38, 0.32], color_max: [0.85, 0.82, 0.75]}
  books:
    choices:
      - {family: diffuse, color_min: [0.05, 0.05, 0.05], color_max: [0.8, 0.6, 0.5]}
      - {family: fabric, weight: 0.4}
  chair:
    choices:
      - {family: diffuse}
      - {family: wood, weight: 0.6}
      - {family: metal, weight: 0.3}
  rug:
    choices:
      - {family: fabric}
environment:
  rotation_deg: {min: 0.0, max: 360.0}
  intensity: {min: 0.5, max: 1.5}
transforms:
  /World/Sun: {rotate_deg: {min: -25.0, max: 25.0}}
  /World/Chair: {rotate_deg: {min: -30.0, max: 30.0}, translate_min: [-0.2, 0.0, -0.2], translate_max: [0.2, 0.0, 0.2]}
lights:
  /World/Sun: {intensity_scale: {min: 0.5, max: 1.5}, temperature_k: {min: 3500.0, max: 6500.0}}
pruning:
  hotspot_radius_m: 0.5
  min_mean_luminance: 0.001   # a dim room by design
seed: 6
