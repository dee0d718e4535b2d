# Perturbation space of the built-in living room (metres, Y up; fov in degrees).
kind: perturbation_space
scene: living_room
hotspots:
  - [0.0, 0.6, -2.0]    # sofa
  - [0.0, 0.45, -0.8]   # coffee table
  - [0.25, 0.6, -0.8]   # metal sphere on the table
  - [1.6, 0.2, -0.6]    # pouf
  - [-1.8, 1.2, -2.2]   # back-left corner
camera_boxes:
  - {min: [-1.8, 1.0, 0.4], max: [1.8, 2.0, 2.2]}
fov_deg: {min: 45.0, max: 70.0}
roll_deg: {min: -4.0, max: 4.0}
up: [0.0, 1.0, 0.0]
materials:
  floor:
    choices:
      - {family: diffuse, color_min: [0.2, 0.12, 0.05], color_max: [0.6, 0.4, 0.25]}
      - {family: diffuse, weight: 0.5}
  walls:
    choices:
      - {family: diffuse, color_min: [0.4, 0.4, 0.4], color_max: [0.9, 0.9, 0.9]}
  sofa:
    choices:
      - {family: diffuse, color_min: [0.05, 0.05, 0.05], color_max: [0.8, 0.5, 0.5]}
  table:
    choices:
      - {family: diffuse}
      - {family: metal, weight: 0.5}
  metal_object:
    choices:
      - {family: metal}
transforms:
  /World/Table: {rotate_deg: {min: -20.0, max: 20.0}, translate_min: [-0.15, 0.0, -0.1], translate_max: [0.15, 0.0, 0.1]}
  /World/Pouf: {rotate_deg: {min: 0.0, max: 45.0}, translate_min: [-0.3, 0.0, -0.3], translate_max: [0.2, 0.0, 0.3]}
lights:
  /World/CeilingLight: {intensity_scale: {min: 0.6, max: 1.6}, temperature_k: {min: 2700.0, max: 6500.0}}
pruning:
  hotspot_radius_m: 0.4   # the pouf and sphere hotspots lie inside their objects
seed: 1
