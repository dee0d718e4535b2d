# Perturbation space of the built-in kitchen (metres, Y up; angles in degrees).
kind: perturbation_space
scene: kitchen
hotspots:
  - [-0.9, 1.0, -1.65]   # copper pot
  - [0.35, 1.0, 0.35]    # kettle
  - [-0.35, 0.93, 0.2]   # pan
  - [-0.3, 1.2, -1.95]   # backsplash
  - [0.0, 0.9, 0.3]      # island
camera_boxes:
  - {min: [-1.7, 1.3, 1.0], max: [1.7, 1.9, 1.8], weight: 2.0}   # facing the counter
  - {min: [1.0, 1.2, -1.0], max: [1.8, 1.8, 0.8]}                # from the side
fov_deg: {min: 45.0, max: 75.0}
roll_deg: {min: -3.0, max: 3.0}
materials:
  steel:
    choices:
      - {family: metal, color_min: [0.65, 0.65, 0.65], color_max: [0.85, 0.85, 0.87], roughness: {min: 0.15, max: 0.5}}
  copper:
    choices:
      - {family: metal, color_min: [0.85, 0.5, 0.35], color_max: [0.98, 0.7, 0.6], roughness: {min: 0.1, max: 0.45}}
      - {family: metal, color_min: [0.9, 0.75, 0.4], color_max: [1.0, 0.85, 0.55], roughness: {min: 0.1, max: 0.4}, weight: 0.5}
  chrome:
    choices:
      - {family: metal, color_min: [0.85, 0.85, 0.85], color_max: [0.95, 0.95, 0.97], roughness: {min: 0.01, max: 0.15}}
  cast_iron:
    choices:
      - {family: metal, color_min: [0.2, 0.2, 0.2], color_max: [0.4, 0.4, 0.4], roughness: {min: 0.4, max: 0.8}}
  cabinets:
    choices:
      - {family: wood}
      - {family: diffuse, roughness: {min: 0.3, max: 0.8}, weight: 0.5}
  backsplash:
    choices:
      - {family: tiles, tile_size_m: {min: 0.05, max: 0.15}}
  floor:
    choices:
      - {family: tiles, tile_size_m: {min: 0.3, max: 0.6}, roughness: {min: 0.2, max: 0.6}}
      - {family: parquet}
transforms:
  /World/Kettle: {rotate_deg: {min: -180.0, max: 180.0}, translate_min: [-0.3, 0.0, -0.15], translate_max: [0.3, 0.0, 0.15]}
  /World/Pot: {translate_min: [-0.3, 0.0, 0.0], translate_max: [0.4, 0.0, 0.0]}
lights:
  /World/CabinetStrip: {intensity_scale: {min: 0.5, max: 1.5}, temperature_k: {min: 2700.0, max: 4500.0}}
  /World/CeilingLight: {intensity_scale: {min: 0.5, max: 1.5}}
pruning:
  hotspot_radius_m: 0.3
seed: 3
