"""The simulator side of the real robot: the robot's own control loop
(`mjsoccer.realrobot`) run against MuJoCo instead of hardware.

* `emulator`: a simulated robot behind a pty (the firmware model of
  `realrobot.fake_robot`) and a simulated camera (a command:
  ``python -m mjsoccer.hil.emulator``).
* `bench_hil`: the loop against the simulator, trial for trial against the
  training simulator's own test, with figures (a command:
  ``python -m mjsoccer.hil.bench_hil``).

It sits above training (it trains quick tables and reads a run's test
seeds) and beside the hardware room, which never imports it.
"""
