"""pneumatic-ctrl: design and simulation of controllers for pneumatic positioners.

Built on python-control. Implements the model and controllers of Sobczyk,
Perondi and Suzuki, *Feedback linearization control with friction
compensation applied to a pneumatic positioning system*.
"""

from .params import Bench, Cylinder, Filters, Friction, ServoValve, Supply
from .paper import paper_bench
from .cylinder import cylinder_block

__all__ = ["Bench", "Cylinder", "Filters", "Friction", "ServoValve", "Supply",
           "paper_bench", "cylinder_block"]
__version__ = "0.1.0"
