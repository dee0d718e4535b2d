# Perturbation space of the built-in bathroom (metres, Y up; angles in degrees).
kind: perturbation_space
scene: bathroom
hotspots:
  - [0.8, 1.5, -1.28]    # mirror
  - [0.8, 0.86, -1.05]   # basin and tap
  - [-0.7, 0.6, -0.93]   # bathtub
  - [1.4, 0.85, 0.2]     # towel on the rail
  - [0.8, 1.95, -1.2]    # bulbs over the mirror
camera_boxes:
  - {min: [-1.2, 1.3, 0.3], max: [0.3, 1.8, 1.1], weight: 2.0}   # by the door
  - {min: [-1.2, 1.1, -0.3], max: [-0.5, 1.7, 0.4]}             # beside the tub
box_choice: volume
fov_deg: {min: 50.0, max: 80.0}
roll_deg: {min: -4.0, max: 4.0}
materials:
  floor_tiles:
    choices:
      - {family: tiles, color_min: [0.15, 0.15, 0.15], color_max: [0.6, 0.6, 0.6], tile_size_m: {min: 0.2, max: 0.4}}
      - {family: tiles, color_min: [0.4, 0.3, 0.2], color_max: [0.8, 0.65, 0.5], weight: 0.5}
  wall_tiles:
    choices:
      - {family: tiles, color_min: [0.6, 0.6, 0.6], color_max: [0.95, 0.95, 0.95], tile_size_m: {min: 0.1, max: 0.2}}
      - {family: tiles, color_min: [0.1, 0.25, 0.35], color_max: [0.4, 0.6, 0.75], weight: 0.5}
      - {family: diffuse, color_min: [0.5, 0.5, 0.45], color_max: [0.9, 0.9, 0.85], roughness: {min: 0.3, max: 0.8}, weight: 0.3}
  vanity:
    choices:
      - {family: wood}
      - {family: diffuse, roughness: {min: 0.2, max: 0.6}, weight: 0.5}
  towel:
    choices:
      - {family: fabric, color_min: [0.05, 0.05, 0.05], color_max: [0.9, 0.9, 0.9]}
  mirror:
    choices:
      - {family: metal, color_min: [0.9, 0.9, 0.9], color_max: [0.98, 0.98, 0.98], roughness: {min: 0.0, max: 0.03}}
  chrome:
    choices:
      - {family: metal, color_min: [0.8, 0.8, 0.8], color_max: [0.95, 0.95, 0.95], roughness: {min: 0.02, max: 0.2}}
      - {family: metal, color_min: [0.8, 0.6, 0.3], color_max: [0.95, 0.8, 0.5], roughness: {min: 0.05, max: 0.3}, weight: 0.3}
lights:
  /World/Bulb0: {intensity_scale: {min: 0.5, max: 1.5}, temperature_k: {min: 2700.0, max: 4500.0}}
  /World/Bulb1: {intensity_scale: {min: 0.5, max: 1.5}, temperature_k: {min: 2700.0, max: 4500.0}}
  /World/Bulb2: {intensity_scale: {min: 0.5, max: 1.5}, temperature_k: {min: 2700.0, max: 4500.0}}
  /World/Downlight: {intensity_scale: {min: 0.3, max: 2.0}}
pruning:
  min_distance_m: 0.15
  hotspot_radius_m: 0.3
seed: 2
