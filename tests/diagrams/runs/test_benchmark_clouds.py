import numpy as np
import pytest

from diagrams.runs.benchmark_clouds import benchmark_clouds


def test_the_views_are_seeded_per_object_and_one_view_is_the_first_of_two(hand, can):
    clouds = benchmark_clouds(can, hand, seed=0)
    full, one, two = clouds["full"], clouds["one view"], clouds["two views"]
    assert full.views == () and np.array_equal(full.points_O, can.points_O)
    assert len(one.views) == 1 and len(two.views) == 2 and one.points_O.shape == two.points_O.shape == (1024, 3)
    assert np.array_equal(one.directions_O, two.directions_O[:1])
    assert np.all(two.directions_O[:, 2] > 0)  # a camera above the table
    again = benchmark_clouds(can, hand, seed=0, clouds=("one view",))
    assert set(again) == {"one view"} and np.array_equal(again["one view"].points_O, one.points_O)
    other = benchmark_clouds(can, hand, seed=1, clouds=("one view",))["one view"]
    assert not np.allclose(other.directions_O, one.directions_O)
    with pytest.raises(ValueError, match=r"clouds \['three views'\]: expected some of \['full', 'one view', "
                                         r"'two views'\]"):
        benchmark_clouds(can, hand, seed=0, clouds=("three views",))
