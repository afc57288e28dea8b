# The protocol v1 station (default_station.yaml's values, which this file does not repeat) with
# one depth camera, as `palmgrasp` and benchmarks/partial_view_sr.py use it: 1 m below the palm
# frame, looking away from the hand (along -z of W), so the object is presented 0.5 m in front
# of it (diagrams/station/cameras.py, `capture_views`). Cameras are not protocol parameters: a
# run with this file is labelled v1.
cameras:
- name: camera0
  renderer_name: vtk
  width: 640
  height: 480
  focal: !FovDegrees {y: 45.0}
  z_near: 0.1
  z_far: 2.0
  clipping_near: 0.05
  clipping_far: 3.0
  X_PB:
    base_frame: world
    translation: [0.0, 0.0, -1.0]
    rotation: !Rpy {deg: [180.0, 0.0, 0.0]}
  rgb: false
  depth: true
