"""A crane of your own: read a TOML description, change a parameter, compare the modes.

Run:  python examples/custom_crane.py [CONFIG.toml]

Default CONFIG is paper_crane.toml next to this script.  The example makes the
upper mast section stiffer and the payload heavier and prints the first natural
frequencies of both cranes side by side.
"""

import sys
from dataclasses import replace
from pathlib import Path

from stackercrane import Crane


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("paper_crane.toml")
    base = Crane.from_toml(path)

    # Crane is a frozen dataclass: modify copies with dataclasses.replace.
    top = base.sections[-1]
    stiffer_top = replace(top, second_moment=1.5 * top.second_moment)  # m^4
    heavier = replace(base.lifting_carriage, payload=2000.0)  # kg
    custom = replace(
        base,
        sections=(*base.sections[:-1], stiffer_top),
        lifting_carriage=heavier,
        name="custom crane: stiffer upper mast, 2 t payload",
    )

    h = 44.0  # lifted-load position in m
    f_base = base.model(load_position=h).modes(5).frequencies_hz[1:]
    f_custom = custom.model(load_position=h).modes(5).frequencies_hz[1:]
    print(f"read {path.name}: {base.name}")
    print(f"load position h_h = {h:g} m")
    print(f"{'mode':>4}  {'base [Hz]':>10}  {'custom [Hz]':>11}  {'change':>7}")
    for j, (fb, fc) in enumerate(zip(f_base, f_custom, strict=True), start=1):
        print(f"{j:>4}  {fb:10.4f}  {fc:11.4f}  {100 * (fc / fb - 1):+6.1f}%")
    print()
    print("TOML of the custom crane (save it and pass it to --config):")
    print(custom.to_toml())


if __name__ == "__main__":
    main()
