"""Generate ``tipin-measured-synthetic.csv``: a SYNTHETIC tip-in "measurement" for ``drivenvh fit tipin``.

Not a vehicle measurement. The physical two-inertia plant of ``scenarios/tipin-2nd-gear.yaml``
(2nd gear, 2000 rpm, f_p = 4.55 Hz, zeta_p = 0.048, engine lag 20 ms) is simulated on a 0.1 ms grid
for 10 s with a +80 N*m tip-in at 1 s and the tip-out 4 s later, unshaped and with the torque
changing continuously. Columns, 1 kHz:

* ``time`` [s];
* ``torque`` [N*m]: the engine torque acting on the driveline (after the lag), noise-free;
* ``acceleration`` [m/s^2]: the vehicle acceleration DEAD_TIME later than the torque channel (an
  unknown acquisition latency), plus white Gaussian sensor noise at SNR_DB (noise RMS = RMS of the
  acceleration about its mean / 10^(SNR_DB/20)), seed SEED.

Run from the repository root: ``.venv/bin/python scenarios/data/make_tipin_measurement.py``.
The tests import :func:`synthetic_measurement` to draw fresh noise.
"""

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parent / "tipin-2nd-gear.yaml"
OVERRIDES = ("controller.shaper=none", "controller.realisation=continuous", "controller.transport_delay=0 s",
             "driver.profile=tipin_tipout", "driver.start_time=1 s", "driver.hold_time=4 s",
             "simulation.duration=10.05 s", "simulation.step=0.1 ms", "simulation.output_step=0.1 ms")
DEAD_TIME = 0.037   # s, acquisition latency of the acceleration channel (a multiple of the 0.1 ms step)
SNR_DB = 20.0
SEED = 20261214
SAMPLE_TIME = 1e-3  # s
DURATION = 10.0     # s of record


def clean_measurement(dead_time=DEAD_TIME):
    """Noise-free record: time [s], torque [N*m], delayed acceleration [m/s^2], true (f_p [Hz], zeta_p [-])."""
    from drivenvh.runners.tipin import run_tipin
    from drivenvh.scenario import load_scenario

    spec = load_scenario(SOURCE, OVERRIDES)
    result = run_tipin(spec, base_dir=SOURCE.parent, shaper="none")
    t = np.asarray(result.datasets["time"].data, float)
    torque = np.asarray(result.datasets["realised_torque"].data, float)
    accel = np.asarray(result.datasets["acceleration"].data, float)
    fine = t[1] - t[0]
    shift = int(round(dead_time / fine))
    every = int(round(SAMPLE_TIME / fine))
    n = int(round(DURATION / SAMPLE_TIME)) + 1
    idx = np.arange(n) * every
    # the acceleration sample at t_k shows the plant at t_k - dead_time (steady before the start)
    return (np.arange(n) * SAMPLE_TIME, torque[idx], accel[np.maximum(idx - shift, 0)],
            result.metrics["plant.resonance_frequency"].value, result.metrics["plant.damping_ratio"].value)


def synthetic_measurement(seed=SEED, snr_db=SNR_DB, dead_time=DEAD_TIME):
    """Record with sensor noise: time [s], torque [N*m], acceleration [m/s^2], f_p [Hz], zeta_p [-]."""
    t, torque, accel, f_p, zeta = clean_measurement(dead_time)
    rng = np.random.default_rng(seed)
    sigma = np.sqrt(np.mean((accel - accel.mean()) ** 2)) / 10 ** (snr_db / 20)
    return t, torque, accel + rng.normal(0.0, sigma, accel.size), f_p, zeta


def main() -> None:
    t, torque, accel, f_p, zeta = synthetic_measurement()
    out = HERE / "tipin-measured-synthetic.csv"
    with out.open("w") as fh:
        fh.write(f"# SYNTHETIC tip-in measurement (scenarios/data/make_tipin_measurement.py): "
                 f"f_p = {f_p:.5g} Hz, zeta_p = {zeta:.4g}, dead time {DEAD_TIME} s, SNR {SNR_DB} dB\n")
        fh.write("time,torque,acceleration\n")
        for row in zip(t, torque, accel, strict=True):
            fh.write(f"{row[0]:.4f},{row[1]:.6g},{row[2]:.6g}\n")
    print(f"wrote {out}: {t.size} rows, f_p = {f_p:.5g} Hz, zeta_p = {zeta:.4g}")


if __name__ == "__main__":
    main()
