"""Frozen dataclasses that are JAX pytrees.

Float parameters are pytree leaves (traced, so a new material does not trigger
a recompile); fields declared with ``static()`` are part of the tree
structure (names, flags, dimensions) and select the compiled code.
"""
from __future__ import annotations

import dataclasses

import jax


def static(default=dataclasses.MISSING):
    """A field that is compile-time structure, not a traced leaf."""
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata={"static": True})
    return dataclasses.field(default=default, metadata={"static": True})


def pytree_dataclass(cls):
    """Decorate ``cls`` as a frozen dataclass registered as a JAX pytree."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)
    data = [f.name for f in fields if not f.metadata.get("static", False)]
    meta = [f.name for f in fields if f.metadata.get("static", False)]
    return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)


def cast_floats(tree, dtype):
    """Cast every floating leaf of ``tree`` to ``dtype`` (float32 runs)."""
    import jax.numpy as jnp

    def _cast(x):
        x = jnp.asarray(x)
        return x.astype(dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x

    return jax.tree_util.tree_map(_cast, tree)
