"""Registries keyed by the names used in case files (fluxes, limiters, boundaries, ...)."""
from __future__ import annotations


def registrar(store: dict, attribute: str | None = None):
    """A decorator factory ``register(name)`` that files objects in ``store``.

    With ``attribute``, the registered object also learns its name
    (``cls.<attribute> = name``).
    """

    def register(name: str):
        def deco(obj):
            store[name] = obj
            if attribute:
                setattr(obj, attribute, name)
            return obj

        return deco

    return register
