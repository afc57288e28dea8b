# The grasp station under the evaluation protocol v1 (docs/protocol.md).
plant:                         # Drake's MultibodyPlantConfig
  time_step: 0.002
  discrete_contact_approximation: lagged
  contact_model: point
contact:
  friction: 0.8
  point_contact_stiffness: 2.0e4  # N/m per geometry (a hand-object pair: 1e4 N/m in series)
  hunt_crossley_dissipation: 5.0  # s/m
hand_driver: !SimHandDriver {}  # or !LcmHandDriver {lcm_bus: default, ...} for a hand over LCM
lcm_buses:
  default: {lcm_url: "udpm://239.255.76.67:7667?ttl=0"}
cameras: []
protocol:
  version: v1
  max_penetration: 0.005       # m; deeper at q fails the pre-check as `penetration`
  joint_limit_tolerance: 0.001 # rad; farther outside the limits fails as `invalid`
  settle_duration: 0.1         # s, object gravity off, joints held at theta
  close_max_duration: 1.0      # s
  closing_speed: 3.0           # rad/s of the flexion targets along the closing directions
  stall_speed: 0.05            # rad/s; closing ends once every joint is slower ...
  stall_duration: 0.1          # ... for this long after the first contact
  squeeze_offset: 0.1          # rad beyond the reached flexion angles
  hold_duration: 2.0           # s with gravity on the object
  success_displacement: 0.02   # m of object displacement over the hold
  gravity: 9.81                # m/s^2
  control_period: 0.004        # s; the protocol systems' update period (a multiple of time_step)
  contact_pressure: 2.0        # N/cm^2; a taxel above it is a contact (the skin reading at zero distance)
  contact_tracking_error: 0.3  # rad; a joint lagging its target by more is blocked (free motion lags 0.12 rad)
tactile:                       # the skin model of the read-only sensors (diagrams/systems/skin_field.py)
  skin_thickness: 0.002        # m
  stiffness: 1000.0            # N/cm^2 per m of skin compression
  device: cpu
