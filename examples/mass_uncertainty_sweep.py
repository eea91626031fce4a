"""How much payload-mass error can the collective take? A sweep beyond case II of the paper.

Runs case I with the controllers believing the payload weighs 0.5 ... 4 kg (truth: 2 kg), all
in parallel in Rust (``nhwmm.simulate_many``), then prints the payload's RMS tracking error
after 4 s and the settled internal-force error, and plots them against the estimate.

    python examples/mass_uncertainty_sweep.py [--out sweep.png] [--points 15] [--duration 20]
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import nhwmm


def sweep(estimates: np.ndarray, duration: float) -> list[nhwmm.Result]:
    """One case-I run per estimated payload mass (the inertia estimate scales with it)."""
    base = nhwmm.paper_case1()
    true_mass = base.to_dict()["payload"]["mass"]
    true_inertia = base.to_dict()["payload"]["inertia"]
    scenarios = [
        base.replace({
            "name": f"estimate {m:.2f} kg",
            "duration": duration,
            "record_every": 10,
            "payload.estimated_mass": float(m),
            "payload.estimated_inertia": float(true_inertia * m / true_mass),
        })
        for m in estimates
    ]
    return nhwmm.simulate_many(scenarios)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="mass_uncertainty_sweep.png", help="figure path")
    parser.add_argument("--points", type=int, default=15, help="number of estimates")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time, s")
    args = parser.parse_args()

    estimates = np.linspace(0.5, 4.0, args.points)
    results = sweep(estimates, args.duration)
    rms = np.array([r.metrics()["payload_rms_error_after_4s"] for r in results])
    internal = np.array([r.metrics()["internal_force_settled_error"] for r in results])

    print(f"{'estimated mass [kg]':>20} {'RMS payload error after 4 s [m]':>32} {'settled internal-force error [N]':>33}")
    for m, e, f in zip(estimates, rms, internal):
        print(f"{m:>20.2f} {e:>32.3e} {f:>33.3e}")

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    a.semilogy(estimates, rms, "o-")
    a.set(xlabel="estimated payload mass (kg)", ylabel="RMS payload error after 4 s (m)",
          title="tracking (true mass 2 kg)")
    b.semilogy(estimates, internal, "o-")
    b.set(xlabel="estimated payload mass (kg)", ylabel="settled |internal force error| (N)",
          title="internal force")
    for ax in (a, b):
        ax.axvline(2.0, color="k", lw=0.8, ls="--")
        ax.grid(True, which="both", alpha=0.3)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
