"""Variants of the method: named, frozen records of the settings they change, found in one registry.

A :class:`Variant` names what it changes of the method's defaults: the
follower's settings (fields of :class:`~goalmap.method.follower_config.FollowerConfig`:
goal space, search, ...) and the exploration's (fields of
:class:`~goalmap.method.exploration.GEPConfig`: noise, focus, ...), and
says whether they are the paper's or ours. An experiment lists its methods
by name; its runner reads the record (:func:`get_variant`) instead of
parsing the name, a run's id holds the name, and the book's figures take the
record's label and colour. Adding one is writing a record and calling
:func:`register_variant` (``tests/test_extension.py`` does it from outside the
library).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType

from goalmap.core.plugins import note_registration

__all__ = ["Variant", "get_variant", "register_variant", "unregister_variant", "variant_names"]

ORIGINS = ("paper", "ours")


@dataclass(frozen=True)
class Variant:
    """One variant of the method (see the module docstring)."""

    name: str
    """Its name as a method of an experiment (``ours-latent-shapefocus``), in run ids and results."""
    label: str
    """Its label in the book's figures and tables."""
    follower: dict = field(default_factory=dict)
    """The :class:`~goalmap.method.follower_config.FollowerConfig` fields it sets (the rest: the defaults)."""
    exploration: dict = field(default_factory=dict)
    """The :class:`~goalmap.method.exploration.GEPConfig` fields it sets (the rest: the defaults)."""
    origin: str = "ours"
    """``"paper"`` where it is the paper's method as the paper gives it, ``"ours"`` where this project chose."""
    color: str | None = None
    """Its colour in the book's figures (``None``: the colour of ``ours``)."""

    def __post_init__(self):
        from goalmap.method.exploration import GEPConfig
        from goalmap.method.follower_config import FollowerConfig

        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a variant needs a name, got {self.name!r}")
        if not isinstance(self.label, str) or not self.label:
            raise ValueError(f"variant {self.name!r} needs a label, got {self.label!r}")
        if self.origin not in ORIGINS:
            raise ValueError(f"origin of variant {self.name!r} must be one of {ORIGINS}, got {self.origin!r}")
        for what, cls in (("follower", FollowerConfig), ("exploration", GEPConfig)):
            given = getattr(self, what)
            if not isinstance(given, dict):
                raise TypeError(f"{what} of variant {self.name!r} must be a dict of {cls.__name__} fields, "
                                f"got {type(given).__name__}")
            unknown = set(given) - {f.name for f in fields(cls)}
            if unknown:
                raise ValueError(f"{what} of variant {self.name!r} names fields {cls.__name__} does not have: "
                                 f"{sorted(unknown)}")
            object.__setattr__(self, what, MappingProxyType(dict(given)))  # frozen all the way down

    def follower_config(self, base):
        """``base`` (a :class:`~goalmap.method.follower_config.FollowerConfig`) with this variant's fields."""
        return replace(base, **self.follower)

    def gep_config(self):
        """The :class:`~goalmap.method.exploration.GEPConfig` of this variant: the defaults with its fields."""
        from goalmap.method.exploration import GEPConfig

        return GEPConfig(**self.exploration)

    @property
    def focused(self) -> bool:
        """Whether its exploration is steered towards the demonstrations."""
        return self.exploration.get("focus_fraction", 0.0) > 0


#: Variants by name (:func:`register_variant`).
VARIANTS: dict[str, Variant] = {}


def register_variant(variant: Variant, *, replace: bool = False) -> Variant:
    """Add ``variant`` to the registry under its name; returns it. A second, different record of one name
    is refused unless ``replace``."""
    if not isinstance(variant, Variant):
        raise TypeError(f"variant must be a Variant, got {type(variant).__name__}")
    if variant.name in VARIANTS and VARIANTS[variant.name] != variant and not replace:
        raise ValueError(f"a variant named {variant.name!r} is already registered")
    VARIANTS[variant.name] = variant
    note_registration()  # the module that registered it: a sweep's workers import it
    return variant


def unregister_variant(name: str) -> Variant:
    """Remove the variant ``name``; returns its record."""
    return VARIANTS.pop(get_variant(name).name)


def get_variant(name: str) -> Variant:
    """The variant registered as ``name`` (``ValueError`` naming the registered ones otherwise)."""
    if name not in VARIANTS:
        raise ValueError(f"method variant must be one of {tuple(VARIANTS)}, got {name!r}")
    return VARIANTS[name]


def variant_names() -> tuple:
    """The registered variants' names, in the order of registration."""
    return tuple(VARIANTS)
