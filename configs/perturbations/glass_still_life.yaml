# Perturbation space of the built-in glass still life (metres, Y up; angles in degrees).
kind: perturbation_space
scene: glass_still_life
hotspots:
  - [-0.3, 0.83, -0.15]   # glass ball
  - [0.0, 0.81, -0.25]    # tumbler
  - [0.33, 0.8, -0.32]    # tinted cube
  - [-0.1, 0.79, -0.05]   # prism
  - [0.05, 0.8, -0.2]     # centre of the table
camera_boxes:
  - {min: [-0.6, 0.95, 0.35], max: [0.6, 1.4, 1.0], weight: 2.0}   # in front
  - {min: [0.6, 0.9, -0.6], max: [1.2, 1.3, 0.4]}                 # from the side
fov_deg: {min: 30.0, max: 55.0}
roll_deg: {min: -5.0, max: 5.0}
materials:
  glass:
    choices:
      - {family: glass, roughness: {min: 0.0, max: 0.05}}
      - {family: glass, roughness: {min: 0.1, max: 0.3}, weight: 0.3}
  tinted_glass:
    choices:
      - {family: glass, tint_min: [0.3, 0.3, 0.3], tint_max: [1.0, 1.0, 1.0]}
  water:
    choices:
      - {family: glass, ior: {min: 1.33, max: 1.34}, roughness: {min: 0.0, max: 0.0}}
  table:
    choices:
      - {family: wood}
      - {family: parquet, weight: 0.5}
  runner:
    choices:
      - {family: fabric}
      - {family: diffuse, weight: 0.3}
  wall:
    choices:
      - {family: diffuse, color_min: [0.3, 0.3, 0.3], color_max: [0.85, 0.85, 0.85]}
      - {family: tiles, weight: 0.3}
environment:
  choices:
    - {family: uniform, color_min: [0.4, 0.45, 0.5], color_max: [1.0, 1.0, 1.0]}
    - {family: sky, sun_radiance: {min: 0.0, max: 50.0}}
  rotation_deg: {min: 0.0, max: 360.0}
  intensity: {min: 0.03, max: 0.25}
transforms:
  /World/StillLife/Ball: {translate_min: [-0.1, 0.0, -0.05], translate_max: [0.05, 0.0, 0.1]}
  /World/StillLife/Cube: {rotate_deg: {min: -45.0, max: 45.0}}
lights:
  /World/Lamp: {intensity_scale: {min: 0.6, max: 1.6}, temperature_k: {min: 2700.0, max: 6500.0}}
pruning:
  min_distance_m: 0.05
  hotspot_radius_m: 0.12
seed: 5
