"""Every key of a composed config is one something reads: a key no schema or component takes is
refused, naming it; so is a ``_target_`` that names nothing importable.

Hydra's ``+key=value`` adds a key past the typed schemas (``neurosmc.config_schema``), and a group
option without a schema (a user's controller or network) takes any key; either way a misspelt or
invented option (``+sim.delay=0.001``, ``+metrics.foo=1``) would be recorded in ``run_info.json``
and change nothing. What reads a key:

- a node typed by a schema dataclass: its fields;
- a node with a ``_target_`` (a class or function Hydra instantiates): the target's parameters (all
  of them when it takes ``**kwargs``), besides Hydra's own ``_target_``, ``_partial_``, ``_args_``,
  ``_recursive_`` and ``_convert_``;
- the values of a list or of a ``grid``, and anything below a node no rule covers (left to the code
  that reads it, as the grid's keys are checked against the components by the grid itself).
"""

from __future__ import annotations

import dataclasses
import inspect

from omegaconf import DictConfig, ListConfig, OmegaConf

HYDRA_KEYS = ("_target_", "_partial_", "_args_", "_recursive_", "_convert_")
FREE = ("grid", "hydra")  # nodes whose keys are data (the grid's swept keys) or Hydra's own


def _nodes(cfg: DictConfig):
    """(dotted path prefix, node) for every mapping of ``cfg`` a rule may cover, in the config's
    order: lists walked into, interpolations, None and missing values not (an interpolation's keys
    are its target's, checked there), the root's free nodes left out."""
    def walk(node, path: str):
        if not isinstance(node, DictConfig | ListConfig) or node._is_none() or node._is_missing() \
                or node._is_interpolation():
            return
        if isinstance(node, ListConfig):
            for i in range(len(node)):
                yield from walk(node._get_node(i), f"{path}{i}.")
            return
        yield path, node
        for key in node.keys():
            if not (path == "" and key in FREE):
                yield from walk(node._get_node(key), f"{path}{key}.")

    yield from walk(cfg, "")


def unread_keys(cfg: DictConfig) -> list[tuple[str, str]]:
    """(dotted key, what would read it) for every key nothing reads, in the config's order."""
    found: list[tuple[str, str]] = []
    for path, node in _nodes(cfg):
        readers = _readers(node)
        if readers is None or readers[1] is None:
            continue
        reader, allowed = readers
        found += [(f"{path}{key}", reader + _shown(allowed)) for key in node.keys()
                  if key not in allowed and not (path == "" and key == "hydra")]
    return found


def _readers(node: DictConfig) -> tuple[str, set[str] | None] | None:
    """(what reads the node's keys, the keys it takes or None for any), or None where no rule holds."""
    kind = OmegaConf.get_type(node)
    if dataclasses.is_dataclass(kind):
        return f"the schema {kind.__name__}", {f.name for f in dataclasses.fields(kind)}
    target = node.get("_target_") if "_target_" in node else None
    if not isinstance(target, str):
        return None
    try:
        parameters = inspect.signature(_target(target)).parameters
    except (TypeError, ValueError):  # a callable whose signature Python cannot read: its own business
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        return None
    return f"{target}", {*parameters, *HYDRA_KEYS}


def _target(name: str):
    """The object a ``_target_`` names (:class:`UnknownTarget` when it does not import)."""
    from hydra.utils import get_object

    try:
        return get_object(name)
    except Exception as exc:  # noqa: BLE001 (any failure to import it is the same mistake)
        cause = exc.__cause__ or exc
        raise UnknownTarget(f"{name} does not import ({' '.join(str(cause).split()) or type(cause).__name__})") \
            from None


class UnknownTarget(ValueError):
    """A ``_target_`` that names nothing importable."""


def unknown_targets(cfg: DictConfig) -> list[tuple[str, str]]:
    """(dotted key of a ``_target_``, why it does not import) for every one that does not."""
    found: list[tuple[str, str]] = []
    for path, node in _nodes(cfg):
        if isinstance(node.get("_target_"), str):
            try:
                _target(node._target_)
            except UnknownTarget as exc:
                found.append((f"{path}_target_", str(exc)))
    return found


def _shown(allowed: set[str]) -> str:
    keys = sorted(k for k in allowed if k not in HYDRA_KEYS)
    return f", which takes {', '.join(keys)}" if keys else ", which takes no option"


def check_keys(cfg: DictConfig, error=ValueError) -> None:
    """``error`` (one line) naming the first ``_target_`` that does not import, else the first key
    of ``cfg`` nothing reads (Hydra's node left out)."""
    unknown = unknown_targets(cfg)
    if unknown:
        key, why = unknown[0]
        raise error(f"{key}: {why}")
    unread = unread_keys(cfg)
    if unread:
        key, reader = unread[0]
        more = f" (and {len(unread) - 1} more: {', '.join(k for k, _ in unread[1:4])})" if len(unread) > 1 else ""
        raise error(f"{key} is read by nothing: it is not an option of {reader}{more}")
