import pytest

from decograsp.errors import ConfigError
from decograsp.objects.catalog import CATALOG
from decograsp.objects.reference_areas import full_mask_area
from decograsp.perception.data.reference_areas import measure_full_mask_areas


def test_stored_full_mask_areas_match_a_fresh_render() -> None:
    """The stored M values are current: regenerate them after changing catalog or camera."""
    names = ("corn", "orange", "electric_drill", "toy_mouse", "sponge")
    fresh = measure_full_mask_areas(names)
    for name in names:
        assert fresh[name] == pytest.approx(full_mask_area(name), rel=0.01), name


def test_every_class_has_an_area_and_it_scales_with_resolution() -> None:
    for name in CATALOG:
        m600 = full_mask_area(name)
        assert m600 > 1000
        assert full_mask_area(name, 300, 300) == pytest.approx(m600 / 4)
    with pytest.raises(ConfigError, match="no full mask area"):
        full_mask_area("unicorn")
