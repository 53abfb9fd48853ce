# The spreads of a navigation unit's errors before calibration: what a dispersed run draws, per run, for
# the vehicle's sensors (infante_sim.sensor_dispersion), and what the filter is told as its calibration
# states' prior when it carries them. 1 sigma; SI units; every entry value, unit, source.
#   literature : Tang et al., Sensors 13 (2013) (a ring-laser INS with a DVL calibrated from 0.3-1 deg and
#                0.2-0.5 %); Troni and Whitcomb, J. Field Robotics 32 (2015) (DVL-IMU alignment errors
#                of tenths of a degree to a degree as installed); Exail's thresholds for a calibrated unit
#                (scale-factor SD < 0.1 %, misalignment SD < 0.1 deg) are what calibration is for
#   assumption : chosen here, see the comment
schema_version: 1
spreads:
  dvl:
    scale_factor:            {value: 3.0e-3, unit: "-",  source: literature}   # 0.3 % (1 sigma)
    misalignment:            {value: 8.7e-3, unit: rad,  source: literature}   # 0.5 deg per axis (1 sigma)
    sound_speed_error:       {value: 3.0,    unit: m/s,  source: assumption}   # a fixed 1500 m/s in 1494-1506 m/s water
    # where the transducer is (the mounting drawing: told to the filter) and how well that was surveyed
    lever_arm_x:             {value: 1.0,    unit: m,    source: assumption}   # ahead of the origin (FRD)
    lever_arm_y:             {value: 0.0,    unit: m,    source: assumption}
    lever_arm_z:             {value: 0.25,   unit: m,    source: assumption}   # below it
    lever_arm_survey:        {value: 0.01,   unit: m,    source: assumption}   # per axis (1 sigma), not told
  pressure:
    bias_pa:                 {value: 700.0,  unit: Pa,   source: datasheet_class}  # 0.01 % of 7 MPa full scale
    density_error:           {value: 3.0,    unit: kg/m^3, source: assumption}     # 0.3 % of 1025 (coastal water)
    atmosphere_error:        {value: 1000.0, unit: Pa,   source: assumption}       # the day's weather, 10 cm of water
  imu:
    # the unit's IMU beyond its noise, biases and walks (sensors.yaml's): the earth's rate read at the datum's
    # latitude (the estimator told of it), scale factors drawn per axis, the gyros' bias instability
    earth_rate:              {value: 7.292115e-5, unit: rad/s, source: literature}  # WGS 84
    gyro_scale_factor:       {value: 1.0e-4, unit: "-",  source: datasheet_class}   # 100 ppm (tactical FOG)
    accel_scale_factor:      {value: 3.0e-4, unit: "-",  source: datasheet_class}   # 300 ppm
    gyro_bias_instability:   {value: 4.8e-8, unit: rad/s, source: datasheet_class}  # 0.01 deg/h, the Allan floor
    gyro_bias_correlation_s: {value: 300.0,  unit: s,    source: assumption}
