# Perturbation space of the built-in courtyard, in Mitsuba world coordinates (metres, Y up:
# the stage is Z-up in centimetres, world = (x, z, -y) / 100). The courtyard spans x, z in
# [-8, 8] with the open side at z = -8; the paving runs to z = -80.
kind: perturbation_space
scene: courtyard
hotspots:
  - [0.0, 1.5, -1.0]     # fountain
  - [0.0, 2.5, 6.5]      # arcade
  - [-5.0, 3.0, -15.0]   # first tree
  - [-3.0, 4.0, -74.0]   # distant buildings
  - [7.0, 2.0, 7.0]      # corner
camera_boxes:
  - {min: [-6.0, 1.2, -6.0], max: [6.0, 2.5, 5.0], weight: 3.0}   # in the courtyard
  - {min: [-4.0, 1.5, -25.0], max: [4.0, 3.0, -12.0]}             # outside, looking back
fov_deg: {min: 40.0, max: 80.0}
roll_deg: {min: -3.0, max: 3.0}
materials:
  paving:
    choices:
      - {family: tiles, color_min: [0.3, 0.28, 0.25], color_max: [0.65, 0.6, 0.52], tile_size_m: {min: 0.3, max: 0.8}, roughness: {min: 0.5, max: 0.9}}
      - {family: diffuse, color_min: [0.2, 0.2, 0.2], color_max: [0.5, 0.48, 0.45], weight: 0.3}
  plaster:
    choices:
      - {family: diffuse, color_min: [0.5, 0.4, 0.3], color_max: [0.9, 0.8, 0.7], roughness: {min: 0.7, max: 1.0}}
  foliage:
    choices:
      - {family: diffuse, color_min: [0.05, 0.15, 0.03], color_max: [0.25, 0.4, 0.15], roughness: {min: 0.6, max: 1.0}}
environment:
  rotation_deg: {min: 0.0, max: 360.0}
  intensity: {min: 0.6, max: 1.5}
transforms:
  /World/Sun: {rotate_deg: {min: -70.0, max: 70.0}}
lights:
  /World/Sun: {intensity_scale: {min: 0.4, max: 1.5}, temperature_k: {min: 4500.0, max: 6500.0}}
pruning:
  hotspot_radius_m: 0.6
seed: 4
