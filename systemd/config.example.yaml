# /etc/mufric-ecu/config.yaml - the service configuration (mufric_ecu/runtime/config.py)
bus: socketcan:can0
fd: true
profile: native          # or ford_fusion_2017, bosch_mm5_abs, or a path
vehicle: bmw_320i        # or a path to your car's YAML
cycle_hz: 1000
output_divisor: 1        # friction frames every cycle
health_hz: 10
step_on: auto            # one estimator step per IMU frame when the IMU comes at cycle_hz (timer: per cycle)
tire_sensor: false       # true: the in-tire accelerometer modules (dbc/mufric_tire.dbc) cap the upper bound
tire_bus: ""             # their own CAN FD interface, e.g. socketcan:can1 (empty: on the bus above)
tire_state: auto         # the learned tire stiffness across restarts: $STATE_DIRECTORY/tire_state.json (off, or a path)
stats_path: /var/cache/mufric-ecu/0.1.0/stats.json   # written on SIGUSR1
realtime:
  sched_fifo_priority: 50
  cpu_affinity: [1]
  mlockall: true
  required: false        # log and continue when the kernel refuses
