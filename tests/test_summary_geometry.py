"""Summary-image geometry (pure): pixel mapping as the NumPy rasteriser's, stadium and capsule outlines,
atlas packing, and cells added back exactly."""
import numpy as np
import pytest

from naturalness_addon import summary_geometry as sg
from naturalness_addon.stats import summary_images as si


def inside_polygon(points, poly):
    """Points inside a convex polygon: on the same side of every edge (either winding)."""
    edges = np.roll(poly, -1, axis=0) - poly
    rel = points[:, None, :] - poly[None]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    return np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)


@pytest.mark.parametrize("view", sorted(si.VIEWS))
def test_view_points_match_the_rasteriser(view):
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(7, 3))
    frame = si.Frame(size=200)
    ours = sg.view_points(pts, view, frame)
    np.testing.assert_allclose(ours[:, :2], si._pixel_coordinates(pts, view, frame))
    # depth is the remaining axis, scaled like the others: the mapping is a scaled rotation (plus offset)
    d = ours - sg.view_points(np.zeros(3), view, frame)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), np.linalg.norm(pts, axis=1) * frame.size / frame.span)
    with pytest.raises(sg.SummaryGeometryError, match="view"):
        sg.view_points(pts, "top", frame)


def test_stadium_is_the_2d_capsule():
    a = np.array([[[30.0, 40.0, 5.0]]])
    b = np.array([[[90.0, 70.0, -3.0]]])
    r = np.array([12.0])
    outline = sg.stadium_vertices(a, b, r, arc=16)[0, 0]
    assert outline.shape == (34, 3) and np.all(outline[:, 2] == 5.0)
    grid = np.stack(np.meshgrid(np.arange(0, 130) + 0.5, np.arange(0, 120) + 0.5), -1).reshape(-1, 2)
    poly = inside_polygon(grid, outline[:, :2])
    exact = si.silhouette(a[0, :, :2], b[0, :, :2], r, 130)[:120].ravel()
    iou = (poly & exact).sum() / (poly | exact).sum()
    assert iou > 0.99
    assert abs(int(poly.sum()) - int(exact.sum())) < 0.01 * exact.sum()  # perimeter-matched radius


def test_degenerate_stadium_is_a_disc():
    p = np.array([[[10.0, 10.0, 0.0]]])
    outline = sg.stadium_vertices(p, p, np.array([4.0]), arc=8)[0, 0, :, :2]
    assert np.allclose(np.linalg.norm(outline - [10, 10], axis=1), 4.0 * np.pi / (16 * np.sin(np.pi / 16)))


def test_capsule_vertices_lie_on_the_capsule():
    t = sg.capsule_template(12, 3)
    rng = np.random.default_rng(2)
    starts, ends = rng.normal(size=(3, 4, 3)) * 10, rng.normal(size=(3, 4, 3)) * 10
    radii = np.array([1.0, 2.0, 0.5, 3.0])
    v = sg.capsule_vertices(starts, ends, radii, t)
    assert v.shape == (3, 4, t.n_vertices, 3)
    # distance of each vertex to the segment: between the polygon's inscribed and scaled radii
    ab = ends - starts
    s = np.clip(np.einsum("nbvk,nbk->nbv", v - starts[:, :, None], ab) / np.einsum("nbk,nbk->nb", ab, ab)[..., None], 0, 1)
    dist = np.linalg.norm(v - (starts[:, :, None] + s[..., None] * ab[:, :, None]), axis=-1)
    scale = np.pi / (12 * np.sin(np.pi / 12))
    assert np.all(dist <= radii[None, :, None] * scale + 1e-9)
    assert np.all(dist >= radii[None, :, None] * 0.999)
    tris = sg.figure_triangles(3, 4, t)
    assert tris.max() == 3 * 4 * t.n_vertices - 1
    # closed surface: every edge is shared by exactly two triangles
    edges = np.sort(np.concatenate([t.triangles[:, [0, 1]], t.triangles[:, [1, 2]], t.triangles[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)


def test_boxes_hold_the_silhouette_and_packing_never_overlaps():
    rng = np.random.default_rng(3)
    starts = rng.uniform(20, 200, size=(40, 5, 3))
    ends = starts + rng.normal(size=(40, 5, 3)) * 30
    radii = rng.uniform(1, 8, size=5)
    boxes = sg.cell_boxes(starts, ends, radii)
    outlines = sg.stadium_vertices(starts, ends, radii)
    assert np.all(outlines[..., 0].min(axis=(1, 2)) >= boxes[:, 0] + 1)
    assert np.all(outlines[..., 1].max(axis=(1, 2)) <= boxes[:, 3] - 1)
    sizes = np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]], axis=1)
    places = sg.pack_boxes(sizes, 512, 512)
    for atlas in {p.atlas for p in places}:
        occupied = np.zeros((512, 512), int)
        for (w, h), p in zip(sizes, places):
            if p.atlas == atlas:
                assert p.col + w <= 512 and p.row + h <= 512
                occupied[p.row:p.row + h, p.col:p.col + w] += 1
        assert occupied.max() == 1
    with pytest.raises(sg.SummaryGeometryError, match="within the 100x100 atlas"):
        sg.pack_boxes(np.array([[50, 150]]), 100, 100)


def test_cells_added_back_count_each_figure_once():
    size = 64
    rng = np.random.default_rng(4)
    masks = rng.random((6, size, size)) < 0.3  # six "figures", each a random mask over the whole frame
    boxes = np.array([[-3, -2, size + 1, size + 5]] * 6)  # boxes larger than the frame: clipped on adding
    sizes = np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]], axis=1)
    places = sg.pack_boxes(sizes, 160, 160)
    atlases = {}
    for m, (c0, r0, _, _), p in zip(masks, boxes, places):
        atlas = atlases.setdefault(p.atlas, np.zeros((160, 160), bool))
        atlas[p.row - r0:p.row - r0 + size, p.col - c0:p.col - c0 + size] = m
    counts = np.zeros((size, size), np.int64)
    added = sum(sg.add_cells(counts, atlases[a], boxes, places, a) for a in atlases)
    assert added == 6 and len(atlases) > 1
    np.testing.assert_array_equal(counts, masks.sum(axis=0))
