"""The crane in its warehouse: racks, compartment moves, cycles, throughput and energy.

:class:`~.rack.Rack` describes the rack face and the duty (TOML), :mod:`.engine`
simulates moves between compartments with travel while hoisting and the
fork's positioning criterion, :mod:`.strategies` makes the travel profile of
each strategy and :mod:`.cycles` composes single, dual and FEM 9.851 cycles,
their mean over the rack, the throughput, the energy and the mast's worst
loads, and :mod:`.duty` the fatigue of the mast under the rack's duty.
"""

from .cycles import RackCycles, mean_cycle_time, rack_cycles, throughput
from .duty import RackFatigue, rack_fatigue
from .rack import AxisLimits, Drive, Rack, default_rack
from .strategies import SHAPED, STRATEGIES

__all__ = [
    "SHAPED",
    "STRATEGIES",
    "AxisLimits",
    "Drive",
    "Rack",
    "RackCycles",
    "RackFatigue",
    "default_rack",
    "mean_cycle_time",
    "rack_cycles",
    "rack_fatigue",
    "throughput",
]
