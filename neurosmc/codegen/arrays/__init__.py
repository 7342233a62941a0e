"""The array form of the lowering: large tensors as strided views of per-seed arrays, their
operations as loops.

The scalar form (:mod:`neurosmc.codegen.lowering` on NumPy object arrays) writes one statement per
tensor element, which is right for the small tensors of a controller or the paper's network but
makes the generated code (and its build time) grow with a network's weights. Here a tensor above
:data:`UNROLL_LIMIT` elements is a :class:`View`: a shape whose element ``idx`` is
``source[offset + Σ_j idx_j · stride_j]`` of a source, which is

- a :class:`Buffer`, a C++ array of SIMD vectors ``V`` (one lane per seed of the group): the
  kernel's large state ``L``, its large per-seed data ``Q``, or the per-thread scratch ``T`` where
  the loops below write what they make;
- :class:`Elementwise`, an element operation of the lowering applied to other views, made lazily:
  nothing is emitted until a consumer asks for an element, so chains of elementwise operations
  become one loop body (and the gradient of a weight feeds its momentum update without being
  stored);
- :class:`Uniform` (one number) or :class:`Numbers` (compile-time numbers).

Views, transposes, broadcasts, slices and no-copy reshapes only change the strides. A reduction
or a matrix product is a loop nest (the product with several independent accumulators per
block, so that it runs at the multiply-add units' rate rather than their latency's); an element
operation is the SAME Python function the scalar form applies to each element (:func:`elementwise`),
here applied once to symbolic elements whose names are C++ index expressions, inside a loop.

Shapes are one seed's (the graph's); the seeds are the lanes of ``V``.

The package: :mod:`~neurosmc.codegen.arrays.views` (the values: index expressions, sources,
strided views), :mod:`~neurosmc.codegen.arrays.loops` (their operations as loop nests) and
:mod:`~neurosmc.codegen.arrays.stores` (stores of new state into the buffers they read).
"""

from neurosmc.codegen.arrays.loops import (
    concatenate,
    elementwise,
    materialize,
    matmul,
    reduce,
    statements_per_element,
    store,
    store_together,
)
from neurosmc.codegen.arrays.stores import store_arrays
from neurosmc.codegen.arrays.views import (
    ACCUMULATORS,
    BLOCK,
    UNROLL_LIMIT,
    Buffer,
    Elementwise,
    Index,
    Numbers,
    Reshaped,
    Uniform,
    View,
    as_view,
    function_of,
    is_contiguous_buffer,
    limit,
    to_objects,
    unroll_limit,
)

__all__ = ["ACCUMULATORS", "BLOCK", "UNROLL_LIMIT", "Buffer", "Elementwise", "Index", "Numbers", "Reshaped",
           "Uniform", "View", "as_view", "concatenate", "elementwise", "function_of", "is_contiguous_buffer", "limit",
           "materialize", "matmul", "reduce", "statements_per_element", "store", "store_arrays", "store_together",
           "to_objects", "unroll_limit"]
