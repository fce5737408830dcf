"""Print the paper's linear model and gains, computed through the package API.

Run: python design/paper_gains.py
"""

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.control.design import (fl_gains, linear_model, lyapunov_bound, paper_pva_gains,
                                   pva_closed_loop_poles, pva_gains)
from pneumatic_ctrl.plant.paper import PAPER_EQ33, PAPER_FL_GAINS, PAPER_PVA_GAINS


def main():
    bench = paper_bench()
    model = linear_model(bench)  # control.linearize at y = L/2, minimal u -> y part
    print("Eq. 33 at mid-stroke:        ours        paper")
    for key in ("b0", "a1", "a2"):
        print(f"  {key:3}                  {getattr(model, key):10.4f}  {PAPER_EQ33[key]:10.4f}")

    fl = fl_gains(settling_time=0.6, overshoot=0.02, third_pole_factor=8.0)
    print("FL gains (Eq. 23):")
    for key in ("k1", "k2", "k3"):
        print(f"  {key:3}                  {getattr(fl, key):10.4f}  {PAPER_FL_GAINS[key]:10.4f}")

    rule, printed = pva_gains(model, fl), paper_pva_gains()
    print("PVA gains (Eq. 32):   rule      printed")
    # the paper names them kp, kv, ka; here kv is only the LuGre sharpness
    for ours, paper in (("k_pos", "kp"), ("k_vel", "kv"), ("k_acc", "ka")):
        print(f"  {ours:5}         {getattr(rule, ours):10.4f}  {PAPER_PVA_GAINS[paper]:10.4f}")
    for g in (rule, printed):
        poles = ", ".join(f"{p:.3f}" for p in sorted(pva_closed_loop_poles(model, g), key=lambda z: z.real))
        print(f"  poles ({g.label}): {poles}")

    ly = lyapunov_bound(fl)
    print(f"Eq. 31 (Q = I): lambda_max(P) = {ly.lambda_max_P:.4f}, factor = {ly.factor:.4f}")


if __name__ == "__main__":
    main()
