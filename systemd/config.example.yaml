# /etc/mufric-ecu/config.yaml - the service configuration (mufric_ecu/runtime/config.py)
bus: socketcan:can0
fd: true
profile: native          # or ford_fusion_2017, bosch_mm5_abs, or a path
vehicle: bmw_320i        # or a path to your car's YAML
cycle_hz: 1000
output_divisor: 1        # friction frames every cycle
health_hz: 10
stats_path: /var/cache/mufric-ecu/0.1.0/stats.json   # written on SIGUSR1
realtime:
  sched_fifo_priority: 50
  cpu_affinity: [1]
  mlockall: true
  required: false        # log and continue when the kernel refuses
