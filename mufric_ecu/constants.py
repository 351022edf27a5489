"""The one home of the constants with a meaning on the bus and in the estimator: message IDs, friction
statuses, service states, the health frame's fault bits and the estimator's fault bits.

The IDs and the status and service-state values are those of ``dbc/mufric.dbc`` (its ``BO_`` lines and
``VAL_`` tables); ``tests/test_constants.py`` holds this module to the DBC, so a change of either shows.
A leaf module: it imports nothing of the package, and numba kernels read these as compile-time globals.
"""

# --- message IDs (dbc/mufric.dbc) -------------------------------------------------------------------
ID_IN = 0x100  # MUFRIC_IN: native estimator inputs
ID_TORQUE = 0x101  # MUFRIC_TORQUE: optional wheel torques
ID_MU_WHEEL = 0x180  # MUFRIC_MU_WHEEL: per-wheel friction
ID_MU_ROAD = 0x181  # MUFRIC_MU_ROAD: the road value
ID_HEALTH = 0x1F0  # MUFRIC_HEALTH: service health
OUTPUT_IDS = (ID_MU_WHEEL, ID_MU_ROAD, ID_HEALTH)

# --- friction status (VAL_ Status_* / MuRoadStatus) ---------------------------------------------------
ST_VALID, ST_NOT_OBSERVABLE, ST_DEGRADED, ST_INVALID = 0, 1, 2, 3
STATUS_NAMES = {ST_VALID: "VALID", ST_NOT_OBSERVABLE: "NOT_OBSERVABLE", ST_DEGRADED: "DEGRADED",
                ST_INVALID: "INVALID"}

# --- service state (VAL_ ServiceState of MUFRIC_HEALTH) ------------------------------------------------
SVC_STARTING, SVC_RUNNING, SVC_DEGRADED, SVC_STOPPING = 0, 1, 2, 3
SERVICE_STATE_NAMES = {SVC_STARTING: "STARTING", SVC_RUNNING: "RUNNING", SVC_DEGRADED: "DEGRADED",
                       SVC_STOPPING: "STOPPING"}

# --- the health frame's ActiveFaults bits (docs/runtime.md, "Fault codes") -----------------------------
FAULT_INPUT_MISSING = 1 << 0  # a required input missing or stale
FAULT_OPTIONAL_MISSING = 1 << 1  # an optional input missing or stale
FAULT_WHEEL_MISSING = 1 << 2
FAULT_CRC = 1 << 3  # E2E CRC failures in the last health period
FAULT_COUNTER = 1 << 4  # alive-counter failures in the last health period
FAULT_BUS_DOWN = 1 << 5  # receive/send errors on the bus, interface down
FAULT_TX_FULL = 1 << 6  # transmit queue full
FAULT_OVERRUN = 1 << 7  # deadline misses in the last health period
FAULT_CLOCK_JUMP = 1 << 8
FAULT_ERROR_FRAMES = 1 << 9
FAULT_TORQUE_IMPLAUSIBLE = 1 << 10  # wheel torques disagree with the 6-DoF force (sign, scale): not used
FAULT_RATE_MISMATCH = 1 << 11  # an input message does not come at its profile's declared rate: its inputs unused
FAULT_STEER_OFFSET = 1 << 12  # a steering angle relative to power-on whose offset is not yet learned: not used
FAULT_TIRE_CHANGED = 1 << 13  # the tires' slip stiffness is not the one learned (a tire change): learned again
FAULT_NAMES = {FAULT_INPUT_MISSING: "input missing", FAULT_OPTIONAL_MISSING: "optional input missing",
               FAULT_WHEEL_MISSING: "wheel speed missing", FAULT_CRC: "E2E CRC errors",
               FAULT_COUNTER: "alive-counter errors", FAULT_BUS_DOWN: "bus down", FAULT_TX_FULL: "transmit queue full",
               FAULT_OVERRUN: "deadline misses", FAULT_CLOCK_JUMP: "clock jump", FAULT_ERROR_FRAMES: "error frames",
               FAULT_TORQUE_IMPLAUSIBLE: "wheel torques implausible",
               FAULT_RATE_MISMATCH: "input rate not the profile's",
               FAULT_STEER_OFFSET: "steering offset not learned", FAULT_TIRE_CHANGED: "tire change detected"}

# --- the estimator's fault bits (returned by the step, kept in diag[D_FAULTS]) --------------------------
F_CORE_MISSING = 1  # ax, ay or yaw rate missing or stale
F_AZ_MISSING = 2
F_ROLL_MISSING = 4
F_PITCH_MISSING = 8
F_STEER_MISSING = 16
F_WHEEL_MISSING = 32
F_STANDSTILL = 64
F_REVERSING = 128
F_BODY_SLIDING = 256  # side-slip rate |a_y - v_x r| beyond sideslip_rate_max: the car slides or spins
F_TORQUE_IMPLAUSIBLE = 512  # wheel torques present but their total disagrees with the 6-DoF force: not used
F_STEER_UNLEARNED = 1024  # a relative steering angle whose offset is not yet learned: not used
F_TIRE_CHANGED = 2048  # the identified slip stiffness moved beyond its uncertainty: other tires, learned again
