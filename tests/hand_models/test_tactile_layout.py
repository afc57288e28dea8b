"""hand_models/tactile_layout.py: taxel counts, taxels on the collision surfaces with outward
normals, another hand model without new code, and malformed layouts."""

import re

import numpy as np
import pytest
import yaml

from hand_models import HandSpec
from hand_models.spec import DEFAULT_YAML
from hand_models.tactile_layout import TactileLayout


@pytest.fixture(scope="module")
def layout(spec) -> TactileLayout:
    return TactileLayout.from_hand(spec)


def test_counts_and_flat_order(spec, layout):
    assert layout.link_names == spec.tactile_links
    assert layout.grid_shapes == ((8, 8),) + ((6, 4),) * 15
    assert layout.num_taxels == 8 * 8 + 15 * 6 * 4 == 424
    assert layout.p_LT.shape == layout.n_L.shape == (424, 3)
    np.testing.assert_array_equal(np.bincount(layout.link_row), [64] + [24] * 15)
    assert [t.kind for t in layout.links] == ["box"] + ["capsule"] * 15
    for grid, taxels in zip(layout.split(layout.p_LT, axis=-2), layout.links):
        np.testing.assert_array_equal(grid, taxels.p_LT, err_msg=taxels.link)
        assert taxels.sheet_H.shape == (taxels.grid[0] + 1, taxels.grid[1] + 1, 2)
    per_link = layout.split(np.arange(424.0)[None].repeat(2, 0))
    assert per_link[0].shape == (2, 8, 8) and per_link[1][1, 0, 1] == 65.0
    with pytest.raises(ValueError, match="expected 424 taxels"):
        layout.split(np.zeros(423))


def _signed_distance_G(kind, size, p_GT):
    """Signed distance to the primitive's surface and its outward normal, points in G."""
    if kind == "box":
        q = np.abs(p_GT) - np.asarray(size) / 2
        distance = np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(axis=-1), 0)
        k = np.argmax(q, axis=-1)
        normal = np.eye(3)[k] * np.sign(np.take_along_axis(p_GT, k[..., None], -1))
        return distance, normal
    radius, length = size
    closest = np.zeros_like(p_GT)
    closest[..., 2] = np.clip(p_GT[..., 2], -length / 2, length / 2)
    offset = p_GT - closest
    return np.linalg.norm(offset, axis=-1) - radius, offset / np.linalg.norm(offset, axis=-1, keepdims=True)


def test_taxels_lie_on_the_collision_surface_with_outward_normals(spec, layout):
    primitives = spec.collision_primitives()
    for taxels in layout.links:
        ((kind, X_LG, size),) = primitives[taxels.link]
        R_GL, p_GLo = X_LG[:3, :3].T, -X_LG[:3, :3].T @ X_LG[:3, 3]
        p_GT = taxels.p_LT.reshape(-1, 3) @ R_GL.T + p_GLo
        n_G = taxels.n_L.reshape(-1, 3) @ R_GL.T
        distance, normal = _signed_distance_G(kind, size, p_GT)
        assert np.abs(distance).max() < 1e-9, taxels.link
        np.testing.assert_allclose(n_G, normal, atol=1e-9, err_msg=taxels.link)
        # Every taxel faces the sensor's side: +z of the link (palmar / curl side).
        assert (taxels.n_L[..., 2] > 0).all(), taxels.link
        assert len(np.unique(taxels.p_LT.reshape(-1, 3).round(12), axis=0)) == taxels.p_LT[..., 0].size


def test_palm_grid_covers_its_inner_face(spec, layout):
    ((_, X_LG, size),) = spec.collision_primitives()["palm"]
    palm = layout.links[0]
    np.testing.assert_allclose(palm.p_LT[..., 2], X_LG[2, 3] + size[2] / 2)
    np.testing.assert_allclose(palm.n_L, np.broadcast_to([0, 0, 1], palm.n_L.shape))
    pitch = np.diff(palm.p_LT[:, 0, 0])
    np.testing.assert_allclose(pitch, size[0] / 8)  # rows along x_H, wrist to fingers


def _write_hand(tmp_path, edit_yaml, rename=None):
    """A sidecar (and, with `rename` = (old, new), a URDF with names changed) in tmp_path."""
    text = DEFAULT_YAML.read_text()
    model = DEFAULT_YAML.with_name("palmhand.urdf")
    if rename is not None:
        urdf = tmp_path / "other.urdf"
        urdf.write_text(model.read_text().replace(*rename))
        text, model = text.replace(*rename), urdf
    cfg = yaml.safe_load(text)
    cfg["model_file"] = str(model)
    edit_yaml(cfg)
    path = tmp_path / "hand.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return HandSpec.load(path)


def test_another_hand_model_gets_sensors_without_new_code(tmp_path):
    def edit(cfg):
        cfg["tactile_layout"] = {"palm": {"grid": [3, 5], "face": "-z"}, "phalanx": {"grid": [2, 3], "face": "+z"}}

    other = _write_hand(tmp_path, edit, rename=("index_", "pointer_"))
    layout = TactileLayout.from_hand(other)
    assert "pointer_distal" in layout.link_names and layout.num_taxels == 15 + 15 * 6
    assert (layout.links[0].n_L[..., 2] == -1).all()


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda c: c.pop("tactile_layout"), "has no 'tactile_layout' section"),
        (lambda c: c["tactile_layout"].pop("phalanx"), "tactile_layout: missing keys ['phalanx']"),
        (lambda c: c["tactile_layout"].update(wrist={}), "tactile_layout: unknown keys ['wrist']"),
        (lambda c: c["tactile_layout"]["palm"].pop("face"), "tactile_layout.palm: missing keys ['face']"),
        (lambda c: c["tactile_layout"]["palm"].update(face="+w"), "tactile_layout.palm.face: unknown face '+w'"),
        (lambda c: c["tactile_layout"]["phalanx"].update(grid=[6, 0]),
         "tactile_layout.phalanx.grid: expected two positive integers [rows, columns], got (6, 0)"),
        (lambda c: c["tactile_layout"]["phalanx"].update(grid=[6]), "tactile_layout.phalanx.grid"),
        (lambda c: c["tactile_layout"]["phalanx"].update(face="+x"),
         "link 'thumb_proximal' (tactile_layout.phalanx) face '+x': the direction is along the capsule's axis"),
        (lambda c: c["tactile_links"].__setitem__(4, "index_knuckle"),
         "link 'index_knuckle' (tactile_layout.phalanx): needs exactly one box or capsule collision "
         "primitive, found []"),
    ],
)
def test_malformed_layout_raises_naming_the_problem(tmp_path, edit, message):
    spec = _write_hand(tmp_path, edit)
    with pytest.raises(ValueError, match=re.escape(message)):
        TactileLayout.from_hand(spec)
