"""Writes dbc/mufric_tire.dbc, the in-tire accelerometer modules' message set (Hong et al.'s sensor):

    python -m mufric_ecu.offline.gen_tire_dbc [-o PATH]

One CAN FD message per wheel (0x300 + wheel), 64 bytes every 1 ms on a dedicated interface at 1 Mbit/s
arbitration and 8 Mbit/s data phase: CRC (E2E profile 5 over bytes 2..63 with a data ID per wheel), an
alive counter, the wheel ID, a block sequence number (consecutive blocks; a gap or a step back discards
the revolution it falls in), the revolution start flag (this block begins a revolution: the module cuts
revolutions opposite the contact patch) and 14 samples of radial and lateral acceleration: 14 kHz, so a
0.13 m contact patch holds 50 samples at 130 km/h.
"""

import argparse
from pathlib import Path

WHEELS = ("FL", "FR", "RL", "RR")
BASE_ID = 0x300
N_SAMPLES = 14
SAMPLE_RATE_HZ = 14000
RADIAL_SCALE = 0.25  # m/s^2 per bit: +-8192 m/s^2 (r omega^2 is 3.8e3 m/s^2 at 130 km/h)
LATERAL_SCALE = 0.05  # m/s^2 per bit: +-1638 m/s^2


def dbc_text() -> str:
    lines = ['VERSION "mufric_tire 1.0"', "", "NS_ :", "\tCM_", "\tBA_DEF_", "\tBA_", "\tBA_DEF_DEF_", "", "BS_:", "",
             "BU_: TIRE_MODULE MUFRIC_ECU", ""]
    attrs = []
    for w, name in enumerate(WHEELS):
        mid = BASE_ID + w
        lines.append(f"BO_ {mid} TIRE_ACC_{name}: 64 TIRE_MODULE")
        lines.append(' SG_ CRC : 0|16@1+ (1,0) [0|65535] "" MUFRIC_ECU')
        lines.append(' SG_ Counter : 16|8@1+ (1,0) [0|255] "" MUFRIC_ECU')
        lines.append(' SG_ WheelId : 24|2@1+ (1,0) [0|3] "" MUFRIC_ECU')
        lines.append(' SG_ RevStart : 26|1@1+ (1,0) [0|1] "" MUFRIC_ECU')
        lines.append(' SG_ BlockSeq : 32|16@1+ (1,0) [0|65535] "" MUFRIC_ECU')
        for k in range(N_SAMPLES):
            lines.append(f' SG_ AccRadial{k:02d} : {64 + 32 * k}|16@1- ({RADIAL_SCALE},0) [-8192|8191.75] "m/s^2" '
                         "MUFRIC_ECU")
            lines.append(f' SG_ AccLateral{k:02d} : {80 + 32 * k}|16@1- ({LATERAL_SCALE},0) [-1638.4|1638.35] "m/s^2" '
                         "MUFRIC_ECU")
        lines.append("")
        attrs += [f'BA_ "GenMsgCycleTime" BO_ {mid} 1;', f'BA_ "VFrameFormat" BO_ {mid} 14;',
                  f'BA_ "CANFD_BRS" BO_ {mid} 1;', f'BA_ "MufricE2EProfile" BO_ {mid} 5;',
                  f'BA_ "MufricE2EDataID" BO_ {mid} {0x1300 + w};']
    for w, name in enumerate(WHEELS):
        lines.append(f'CM_ BO_ {BASE_ID + w} "In-tire accelerometer block of the {name} wheel: {N_SAMPLES} samples at '
                     f'{SAMPLE_RATE_HZ} Hz, oldest first.";')
    lines += ['BA_DEF_ "BusType" STRING ;', 'BA_DEF_ "Baudrate" INT 10000 1000000;',
              'BA_DEF_ "BaudRateCANFD" INT 100000 12000000;', 'BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;',
              ('BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved",'
               '"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",'
               '"StandardCAN_FD","ExtendedCAN_FD";'),
              'BA_DEF_ BO_ "CANFD_BRS" ENUM "0","1";', 'BA_DEF_ BO_ "MufricE2EProfile" INT 0 22;',
              'BA_DEF_ BO_ "MufricE2EDataID" INT 0 65535;', 'BA_DEF_DEF_ "BusType" "CAN FD";',
              'BA_DEF_DEF_ "Baudrate" 1000000;', 'BA_DEF_DEF_ "BaudRateCANFD" 8000000;',
              'BA_DEF_DEF_ "GenMsgCycleTime" 0;', 'BA_DEF_DEF_ "VFrameFormat" "StandardCAN_FD";',
              'BA_DEF_DEF_ "CANFD_BRS" "1";', 'BA_DEF_DEF_ "MufricE2EProfile" 0;', 'BA_DEF_DEF_ "MufricE2EDataID" 0;',
              'BA_ "BusType" "CAN FD";', 'BA_ "Baudrate" 1000000;', 'BA_ "BaudRateCANFD" 8000000;']
    lines += attrs
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m mufric_ecu.offline.gen_tire_dbc", description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", default=str(Path(__file__).resolve().parents[2] / "dbc" / "mufric_tire.dbc"))
    args = ap.parse_args(argv)
    Path(args.o).write_text(dbc_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
