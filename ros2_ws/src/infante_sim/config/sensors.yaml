# INFANTE's navigation sensors: datasheet-class figures. SI units; every entry value, unit, source.
#   datasheet_class : the order of magnitude of that grade of sensor (shared/notes/navigation.md);
#                     not one product's datasheet: replace with your unit's figures
#   assumption      : chosen here, see the comment
# Grade: a FOG inertial navigation unit with its gyrocompass heading (iXblue Octans / PHINS class:
# heading 0.1 deg secant latitude, roll and pitch 0.01 deg), the grade a DVL-aided INS needs to be
# quoted at 0.1-1 % of distance travelled; a MEMS AHRS (0.5-2 deg of heading) drifts 1-3 %.
# Frames: the IMU and the DVL are taken at the centre of gravity, aligned with the body frame (FRD);
# a mounting offset is for the node's /tf_static, not modelled here.
schema_version: 1
sensors:
  imu:
    rate_hz:                     {value: 100.0,  unit: Hz,          source: assumption}
    gyro_noise_density:          {value: 2.9e-6, unit: rad/s/sqrt(Hz), source: datasheet_class}  # ARW 0.01 deg/sqrt(h): tactical FOG
    gyro_bias_random_walk:       {value: 5.0e-9, unit: rad/s/sqrt(s),  source: datasheet_class}  # FOG: the bias wanders ~0.06 deg/h in an hour
    gyro_bias_initial:           {value: 2.4e-7, unit: rad/s,       source: datasheet_class}  # 0.05 deg/h turn-on bias (1 sigma)
    accel_noise_density:         {value: 6.0e-4, unit: m/s^2/sqrt(Hz), source: datasheet_class}  # VRW 0.036 m/s/sqrt(h)
    accel_bias_random_walk:      {value: 3.0e-5, unit: m/s^2/sqrt(s),  source: datasheet_class}
    accel_bias_initial:          {value: 5.0e-3, unit: m/s^2,       source: datasheet_class}  # 0.5 mg
    # Off here (the seed's cases fly without them): the earth's rate the gyros read (7.292115e-5 rad/s when on, at
    # the datum's latitude; the estimator, told, takes it out); scale factors drawn per axis per run (a tactical
    # FOG's 100 ppm, its accelerometers' 300 ppm); the gyro's bias instability as the Allan deviation's floor
    # (a FOG of this class: 0.01 deg/h = 4.8e-8 rad/s) with the correlation time of its Gauss-Markov model.
    earth_rate:                  {value: 0.0,    unit: rad/s,       source: assumption}
    gyro_scale_factor_sigma:     {value: 0.0,    unit: "-",         source: datasheet_class}
    accel_scale_factor_sigma:    {value: 0.0,    unit: "-",         source: datasheet_class}
    gyro_bias_instability:       {value: 0.0,    unit: rad/s,       source: datasheet_class}
    gyro_bias_correlation_s:     {value: 0.0,    unit: s,           source: assumption}
  ahrs:
    roll_pitch_noise:            {value: 1.7e-4, unit: rad,         source: datasheet_class}  # 0.01 deg
    heading_noise:               {value: 8.7e-4, unit: rad,         source: datasheet_class}  # 0.05 deg per reading
    heading_bias:                {value: 2.2e-3, unit: rad,         source: datasheet_class}  # 0.1 deg sec(38.7 deg) = 0.128 deg (1 sigma, drawn per run)
  dvl:
    rate_hz:                     {value: 5.0,    unit: Hz,          source: assumption}
    scale_noise:                 {value: 3.0e-3, unit: "-",         source: datasheet_class}  # 0.3 % of speed
    offset_noise:                {value: 2.0e-3, unit: m/s,         source: datasheet_class}  # +/- 2 mm/s
    bottom_lock_range:           {value: 90.0,   unit: m,           source: datasheet_class}  # a 600 kHz unit's altitude limit
    # The errors a DVL-aided INS calibrates out, off here (the seed's cases and the truth-fed scenarios fly
    # without them). A calibrated unit is left with a scale-factor SD under 0.1 % and a misalignment SD
    # under 0.1 deg (Exail's calibration thresholds); before calibration, a mounting is off by tenths of a
    # degree to a degree and the scale by tenths of a percent (Tang et al., Sensors 13, 2013; Troni and
    # Whitcomb, J. Field Robotics 32, 2015). Sound speed: a unit set for 1500 m/s in water of 1495 m/s
    # reads 0.33 % fast.
    scale_factor:                {value: 0.0,    unit: "-",         source: datasheet_class}  # (1 + k) v
    misalignment_roll:           {value: 0.0,    unit: rad,         source: datasheet_class}  # DVL axes in the body's
    misalignment_pitch:          {value: 0.0,    unit: rad,         source: datasheet_class}
    misalignment_yaw:            {value: 0.0,    unit: rad,         source: datasheet_class}
    lever_arm_x:                 {value: 0.0,    unit: m,           source: assumption}       # origin -> transducer, FRD
    lever_arm_y:                 {value: 0.0,    unit: m,           source: assumption}
    lever_arm_z:                 {value: 0.0,    unit: m,           source: assumption}
    sound_speed_error:           {value: 0.0,    unit: m/s,         source: assumption}       # assumed less the water's
    sound_speed:                 {value: 1500.0, unit: m/s,         source: assumption}       # the water's
    # What the navigation filter is told of an uncalibrated mounting (its calibration states' prior; 0: the
    # filter carries none, as the seed's cases and the truth-fed scenarios fly): the spreads of the errors
    # above before calibration, as config/sensor_spreads.yaml draws them.
    calibration_scale_sigma:     {value: 0.0,    unit: "-",         source: assumption}
    calibration_misalignment_sigma: {value: 0.0, unit: rad,         source: assumption}
    # Water track (the velocity through a water layer below, each ping beside the bottom track), off here; a
    # unit of this class gives it to about 0.5 % of speed +/- 5 mm/s (a scenario's sensors.water_track_noise).
    water_track_scale_noise:     {value: 0.0,    unit: "-",         source: datasheet_class}
    water_track_offset_noise:    {value: 0.0,    unit: m/s,         source: datasheet_class}
    # Over a seabed map (a scenario's terrain): four Janus beams at 30 deg give the altitude, as a fraction of
    # it (a 600 kHz unit's range accuracy, about 1 % of the slant range).
    beam_angle:                  {value: 0.5236, unit: rad,         source: datasheet_class}  # 30 deg from the axis
    altitude_noise:              {value: 0.01,   unit: "-",         source: datasheet_class}
  pressure:
    rate_hz:                     {value: 10.0,   unit: Hz,          source: assumption}
    full_scale:                  {value: 7.0e+6, unit: Pa,          source: assumption}       # 700 m of water, above the 500 m rating
    accuracy_of_full_scale:      {value: 1.0e-4, unit: "-",         source: datasheet_class}  # 0.01 % FS: 700 Pa, 7 cm of water
    water_density:               {value: 1025.0, unit: kg/m^3,      source: assumption}       # sea water
    atmosphere:                  {value: 101325.0, unit: Pa,        source: assumption}       # standard atmosphere
    # The unit's errors, off here: an offset within the 0.01 % FS accuracy (700 Pa, 7 cm of water), the water's
    # density against the 1025 kg/m^3 assumed (1020-1030 in coastal water: 0.3 %, 3 kg/m^3) and the day's
    # atmosphere against the standard one (weather: +/- 1-3 kPa, 10-30 cm of water). And what the filter is told
    # of them (its depth-offset and density-scale states' prior; 0: it carries none).
    bias_pa:                     {value: 0.0,    unit: Pa,          source: datasheet_class}
    density_error:               {value: 0.0,    unit: kg/m^3,      source: assumption}
    atmosphere_error:            {value: 0.0,    unit: Pa,          source: assumption}
    bias_sigma_pa:               {value: 0.0,    unit: Pa,          source: assumption}
    density_sigma:               {value: 0.0,    unit: kg/m^3,      source: assumption}
    atmosphere_sigma_pa:         {value: 0.0,    unit: Pa,          source: assumption}
  gnss:
    rate_hz:                     {value: 1.0,    unit: Hz,          source: assumption}
    horizontal_noise:            {value: 2.5,    unit: m,           source: datasheet_class}  # standalone GNSS (1 sigma per axis)
    antenna_depth_max:           {value: 0.3,    unit: m,           source: assumption}       # above it the antenna is out of the water
    datum_latitude:              {value: 38.7,   unit: deg,         source: assumption}       # off Lisbon (IST, where INFANTE sailed)
    datum_longitude:             {value: -9.4,   unit: deg,         source: assumption}
