"""Actuators: size the gearbox, map speed to PWM, and track a joint setpoint with the PID loop.

Run: python examples/quadruped_actuator_control.py [CYCLES]
"""

import math
import sys

from aquarom.quadruped import (
    MOTOR_PRESETS,
    PAPER_DRIVE,
    PAPER_PWM_MAP,
    PID_PRESETS,
    RPM,
    TABLE6_SETPOINTS,
    JointRequirement,
    simulate_joint,
    size_gearbox,
    table_pwm_map,
    tracking_mse,
)

cycles = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
motor = MOTOR_PRESETS["bluerobotics-table4"]
s = size_gearbox(JointRequirement(peak_torque=16.02, peak_speed=4.32 * RPM), motor, efficiency_per_stage=1.0)
print(
    f"{s.gearbox.stages} stages of {s.gearbox.stage_ratio:g}: {s.output_speed_rpm:.3f} rpm, {s.output_torque:.2f} N m"
)

fitted = table_pwm_map()  # monotone fit of Table 4 with the +-25 us dead band
for rpm in (-1120, -200, 0, 200, 1090):
    print(
        f"{rpm:6d} rpm -> eq. 9 {float(PAPER_PWM_MAP.pwm(rpm * RPM)):7.1f} us, fitted {float(fitted.pwm(rpm * RPM)):7.1f} us"
    )

for cmd_name, cmd in (("eq. 9", PAPER_PWM_MAP), ("fitted", fitted)):
    r = simulate_joint(
        PAPER_DRIVE, TABLE6_SETPOINTS["q1"], gains=PID_PRESETS["paper-q1"], cycles=cycles, command_map=cmd
    )
    print(
        f"Q1 with the {cmd_name} map: MSE {tracking_mse(r):.3g} rad^2 = {tracking_mse(r, unit='rev'):.3g} rev^2, "
        f"max error {max(abs(r['error'])) * 180 / math.pi:.3f} deg"
    )
