# The grasp station of `palmgrasp pick` and the hand-sim it drives (default_station.yaml's values,
# which this file does not repeat): the hand over LCM, and one depth camera over LCM that sees
# the workspace at (0, 0.5, 0) m in W, away from the hand, obliquely from 0.5 m (so a box is not
# seen face-on). Start the hand-sim with the object there:
#   palmgrasp hand-sim --config diagrams/station/pick_station.yaml --object-at 0 0.5 0
hand_driver: !LcmHandDriver {}
cameras:
- name: camera0
  renderer_name: vtk
  width: 320
  height: 240
  fps: 10.0
  focal: !FovDegrees {y: 45.0}
  z_near: 0.1
  z_far: 2.0
  clipping_near: 0.05
  clipping_far: 3.0
  X_PB:
    base_frame: world
    translation: [0.0, 0.8536, 0.3536]
    rotation: !Rpy {deg: [135.0, 0.0, 0.0]}
  rgb: false
  depth: true
