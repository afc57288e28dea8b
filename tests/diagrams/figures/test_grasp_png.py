"""diagrams/figures/grasp_png.py: every grasp figure is drawn in the object frame O and says so."""

import numpy as np
from matplotlib.image import imread
from pydrake.math import RigidTransform, RollPitchYaw

from diagrams.figures.grasp_png import grasp_figure, grasp_meshes_O, hand_meshes_W, render_grasp_png


def link_poses(hand, X_AB):
    """Every link at X_AB @ (a pose of its own), so the hand is spread out and each link distinct."""
    return {link: X_AB @ RigidTransform(RollPitchYaw(0.1 * k, 0.0, 0.2), [0.01 * k, 0.0, 0.02]).GetAsMatrix4()
            for k, link in enumerate(hand.link_names)}


def test_the_object_is_at_the_origin_and_the_hand_where_it_is_in_O(hand, can):
    X_WO = RigidTransform(RollPitchYaw(0.3, -0.7, 2.0), [0.4, -1.5, 19.0]).GetAsMatrix4()  # fallen, turned
    X_OL = link_poses(hand, np.eye(4))
    X_WL = {link: X_WO @ X for link, X in X_OL.items()}
    hand_O, object_O = grasp_meshes_O(hand, X_WL, can, X_WO)
    np.testing.assert_allclose(object_O.vertices, can.trimesh().vertices)
    for found, expected in zip(hand_O, hand_meshes_W(hand, X_OL)):
        np.testing.assert_allclose(found.vertices, expected.vertices, atol=1e-12)


def test_the_title_names_the_frame_on_its_first_line(hand, can):
    X_WL = link_poses(hand, np.eye(4))
    figure = grasp_figure(hand, X_WL, can, np.eye(4), "can grasp 3: closed grasp\nthen in the hold: held")
    assert figure._suptitle.get_text() == "can grasp 3: closed grasp (frame O)\nthen in the hold: held"
    assert [axes.get_xlabel() for axes in figure.axes] == ["x_O (m)", "x_O (m)"]
    assert grasp_figure(hand, X_WL, can, np.eye(4))._suptitle.get_text() == "(frame O)"


def test_a_png_is_written(tmp_path, hand, can):
    path = render_grasp_png(tmp_path / "grasp.png", hand, link_poses(hand, np.eye(4)), can, np.eye(4), "at q")
    image = imread(path)
    assert image.shape[:2] == (550, 1100) and image[..., :3].std() > 0.01  # 10 x 5 in at 110 dpi, not blank
