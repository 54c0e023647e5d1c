"""Quick start: the paper's crane, its natural frequencies at three load positions.

Run:  python examples/quickstart.py
"""

from stackercrane import Crane


def main() -> None:
    crane = Crane()  # the crane of Table 1 of Hajdu & Gáspár (SI units)
    print(crane.name)
    print(f"mast height {crane.height:g} m, total mass {crane.total_mass:.0f} kg")
    for h in (1.0, 22.0, 44.0):  # lifted-load positions in m
        model = crane.model(load_position=h)
        modes = model.modes(5)  # rigid travel mode + 4 flexible modes
        freqs = ", ".join(f"{f:.3f}" for f in modes.frequencies_hz[1:])
        zetas = ", ".join(f"{100 * z:.2f}" for z in modes.damping_ratios[1:])
        print(f"h_h = {h:4.0f} m: N_d = {model.dof}, f = {freqs} Hz, zeta = {zetas} %")


if __name__ == "__main__":
    main()
