"""Lower an aten graph (captured from ordinary torch code) onto symbolic per-seed scalars.

A graph captured for ONE seed (:mod:`neurosmc.codegen.capture`) is interpreted node by node on
NumPy object arrays of the same shapes as torch's tensors, whose elements are Python numbers
(constants) or :class:`~neurosmc.codegen.symbolic.Var` values (one per seed: a SIMD lane each).
NumPy's broadcasting, ``matmul``, reshapes, transposes and reductions work on object arrays as they
do on numbers, so shapes follow torch's exactly and each element operation records one statement.
A node whose inputs are all constants is evaluated by torch itself (constant folding with torch's
own semantics). Tensor constants of a floating type held by the traced code (a controller's gains,
say) are handed to a ``constant`` callback, which may turn them into run-time data so that a new
value does not mean a new kernel; Python numbers in the graph are compiled in.

:data:`SUPPORTED` lists the aten operations; anything else raises :class:`UnsupportedOperation`
naming the operation and the component, which the fast path turns into a fallback.

Element kinds: a floating or integer tensor holds numbers and Vars, a bool tensor holds Python
bools and :class:`~neurosmc.codegen.symbolic.Mask` values. The generated code computes in one
floating type (the run's), so conversions between floating types are the identity there and
integers are held exactly as floating values (below 2^53 in float64, 2^24 in float32).

The package: :mod:`~neurosmc.codegen.lowering.elements` (one element's semantics),
:mod:`~neurosmc.codegen.lowering.operations` (the operations table, by documentation group) and
:mod:`~neurosmc.codegen.lowering.interpreter` (a graph run node by node).
"""

from neurosmc.codegen.lowering.elements import UnsupportedOperation, as_number
from neurosmc.codegen.lowering.interpreter import Lowering, unknown_operations
from neurosmc.codegen.lowering.operations import (
           SUPPORTED,
           TABLE,
           as_array,
           from_tensor,
           is_constant,
           supported_markdown,
)

__all__ = ["SUPPORTED", "TABLE", "Lowering", "UnsupportedOperation", "as_array", "as_number", "from_tensor",
           "is_constant", "supported_markdown", "unknown_operations"]
