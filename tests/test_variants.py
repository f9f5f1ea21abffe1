"""Variants of the method are records (goalmap.method.variants): what they change, their origin, their label."""

import pytest

import goalmap.experiments  # noqa: F401  (registers the catalogue's variants)
from goalmap.experiments.catalog import trajectory_goals
from goalmap.method.exploration import GEPConfig
from goalmap.method.follower_config import FollowerConfig
from goalmap.method.variants import Variant, get_variant, register_variant, unregister_variant, variant_names
from goalmap.plots import method_color, method_label


def test_the_catalogues_variants_are_registered_with_what_they_change():
    names = variant_names()
    assert {"ours-sigma0.01", "ours-sigma0.1", "ours-sigma0.5", "ours-latent-shapefocus"} <= set(names)
    sigma = get_variant("ours-sigma0.5")
    assert dict(sigma.exploration) == {"noise": 0.5} and sigma.origin == "paper"
    assert sigma.gep_config() == GEPConfig(noise=0.5)
    shape = get_variant("ours-latent-shapefocus")
    assert shape.focused and not get_variant("ours-latent").focused
    assert shape.follower_config(FollowerConfig()).goal_space == "latent"
    assert trajectory_goals.variant("ours").origin == "paper" and "ours" not in names  # T1's own record


def test_the_book_labels_and_colours_come_from_the_records():
    assert method_label("ours-sigma0.5") == "ours, $\\sigma$ = 0.5"
    assert method_label("ours-latent-shapefocus") == get_variant("ours-latent-shapefocus").label
    assert method_color("ours-latent") == "#17becf"
    v = register_variant(Variant("ours-test-label", "ours, a test", follower={"search": "enumerate"}))
    try:
        assert method_label("ours-test-label") == "ours, a test" and method_color("ours-test-label") == "#1f77b4"
    finally:
        unregister_variant("ours-test-label")
    assert v.follower["search"] == "enumerate"


def test_a_record_is_frozen_and_checked():
    v = Variant("ours-x", "x", exploration={"noise": 0.2})
    with pytest.raises(TypeError):
        v.exploration["noise"] = 0.3  # read-only, all the way down
    with pytest.raises(ValueError, match="exploration.*nois"):
        Variant("ours-x", "x", exploration={"nois": 0.2})
    with pytest.raises(ValueError, match="follower.*goalspace"):
        Variant("ours-x", "x", follower={"goalspace": "latent"})
    with pytest.raises(ValueError, match="origin"):
        Variant("ours-x", "x", origin="theirs")
    with pytest.raises(TypeError, match="follower"):
        Variant("ours-x", "x", follower=[("search", "cem")])
    with pytest.raises(ValueError, match="ours-nothing"):
        get_variant("ours-nothing")


def test_one_name_one_record():
    register_variant(Variant("ours-once", "once", exploration={"noise": 0.2}))
    try:
        register_variant(Variant("ours-once", "once", exploration={"noise": 0.2}))  # the same record: fine
        with pytest.raises(ValueError, match="already registered"):
            register_variant(Variant("ours-once", "once", exploration={"noise": 0.3}))
    finally:
        unregister_variant("ours-once")
