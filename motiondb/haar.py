"""Viola-Jones object detection with boosted Haar-feature cascades in OpenCV's XML format.

The opencv-python wheels from 5.0 on no longer carry ``cv2.CascadeClassifier`` nor the trained
cascade files, so MotionDB evaluates the cascades itself: the files (``haarcascade_*.xml``, e.g.
from Debian's ``opencv-data`` package) are parsed into flat arrays and every window of an image
pyramid runs through the stages in a numba kernel.

Evaluation follows the cascade format's definitions: a window of the cascade's size (W, H) at
(x, y) of a scaled image; a feature is Σ wₖ · (pixel sum of rectangle k); a tree node sends the
window left when the feature value < threshold · σ, with σ = √(A·Σp² − (Σp)²) over the window
inset by one pixel (area A), else right; a stage passes when the sum of its trees' leaf values
reaches the stage threshold. Hits of all scales are clustered as in OpenCV's groupRectangles.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import cv2
import numba
import numpy as np

from motiondb.errors import InputError

Box = tuple[int, int, int, int]  # x, y, width, height in pixels


@dataclass(frozen=True, eq=False)
class Cascade:
    """A boosted cascade of Haar-feature trees as flat arrays (see the module docstring)."""

    name: str
    window: tuple[int, int]  # width, height
    stage_first: np.ndarray  # (n_stages + 1,) index of each stage's first tree
    stage_threshold: np.ndarray  # (n_stages,)
    tree_first_node: np.ndarray  # (n_trees + 1,)
    tree_first_leaf: np.ndarray  # (n_trees + 1,)
    node_children: np.ndarray  # (n_nodes, 2) left, right: > 0 node index, ≤ 0 −leaf index
    node_feature: np.ndarray  # (n_nodes,)
    node_threshold: np.ndarray  # (n_nodes,)
    leaves: np.ndarray  # (n_leaves,)
    feature_first: np.ndarray  # (n_features + 1,) index of each feature's first rectangle
    rects: np.ndarray  # (n_rects, 4) x, y, width, height in the window
    rect_weight: np.ndarray  # (n_rects,)


def _numbers(element: ET.Element | None, path: Path, what: str) -> list[float]:
    if element is None or element.text is None:
        raise InputError(path, f"cascade: missing <{what}>")
    try:
        return [float(v) for v in element.text.split()]
    except ValueError as exc:
        raise InputError(path, f"cascade: <{what}> is not a list of numbers") from exc


def load_cascade(path: str | Path) -> Cascade:
    """Parse a Haar cascade XML file (OpenCV's ``opencv-cascade-classifier`` format).

    Raises InputError naming the file for anything else: missing file, not XML, other feature
    types (LBP, HOG), tilted features (not supported) or inconsistent indices.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "cascade file not found")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError(path, f"not an XML file ({exc})") from exc
    node = root.find("cascade")
    if node is None:
        node = root.find("*[@type_id='opencv-cascade-classifier']")
    if node is None:
        raise InputError(path, "no <cascade> element: not an OpenCV cascade classifier file")
    kind = (node.findtext("featureType") or "").strip()
    if kind != "HAAR" or (node.findtext("stageType") or "").strip() != "BOOST":
        raise InputError(path, f"cascade: only boosted HAAR cascades are supported, got {kind!r}")
    try:
        window = (int(node.findtext("width") or ""), int(node.findtext("height") or ""))
    except ValueError as exc:
        raise InputError(path, "cascade: <width>/<height> missing or not integers") from exc
    stage_first, stage_thr, tree_node, tree_leaf = [0], [], [0], [0]
    children, feature, node_thr, leaves = [], [], [], []
    for stage in node.iterfind("stages/_"):
        stage_thr.append(_numbers(stage.find("stageThreshold"), path, "stageThreshold")[0])
        for tree in stage.iterfind("weakClassifiers/_"):
            values = _numbers(tree.find("internalNodes"), path, "internalNodes")
            if len(values) % 4:
                raise InputError(path, "cascade: <internalNodes> not in groups of 4")
            for left, right, index, threshold in zip(*[iter(values)] * 4, strict=True):
                children.append((int(left), int(right)))
                feature.append(int(index))
                node_thr.append(threshold)
            leaves += _numbers(tree.find("leafValues"), path, "leafValues")
            tree_node.append(len(feature))
            tree_leaf.append(len(leaves))
        stage_first.append(len(tree_node) - 1)
    feature_first, rects, weights = [0], [], []
    for item in node.iterfind("features/_"):
        if (item.findtext("tilted") or "0").strip() == "1":
            raise InputError(path, "cascade: tilted Haar features are not supported")
        for rect in item.iterfind("rects/_"):
            numbers = _numbers(rect, path, "rects/_")
            if len(numbers) != 5:
                raise InputError(path, "cascade: a rectangle needs x y width height weight")
            rects.append([int(v) for v in numbers[:4]])
            weights.append(numbers[4])
        feature_first.append(len(rects))
    if not stage_thr or not feature:
        raise InputError(path, "cascade: no stages")
    if max(feature) >= len(feature_first) - 1 or min(feature) < 0:
        raise InputError(path, "cascade: a tree refers to a feature that is not defined")
    return Cascade(
        name=path.stem,
        window=window,
        stage_first=np.array(stage_first, dtype=np.int64),
        stage_threshold=np.array(stage_thr, dtype=np.float64),
        tree_first_node=np.array(tree_node, dtype=np.int64),
        tree_first_leaf=np.array(tree_leaf, dtype=np.int64),
        node_children=np.array(children, dtype=np.int64).reshape(-1, 2),
        node_feature=np.array(feature, dtype=np.int64),
        node_threshold=np.array(node_thr, dtype=np.float64),
        leaves=np.array(leaves, dtype=np.float64),
        feature_first=np.array(feature_first, dtype=np.int64),
        rects=np.array(rects, dtype=np.int64).reshape(-1, 4),
        rect_weight=np.array(weights, dtype=np.float64),
    )


@numba.njit(cache=True, nogil=True)
def _scan(
    integral, squares, window_w, window_h, step,
    stage_first, stage_threshold, tree_first_node, tree_first_leaf,
    node_children, node_feature, node_threshold, leaves, feature_first, rects, rect_weight,
):
    """Top-left corners (k, 2) of the windows that pass every stage."""
    rows, cols = integral.shape[0] - 1, integral.shape[1] - 1
    area = (window_w - 2) * (window_h - 2)
    hits = []
    for y in range(0, rows - window_h + 1, step):
        for x in range(0, cols - window_w + 1, step):
            y0, x0, y1, x1 = y + 1, x + 1, y + window_h - 1, x + window_w - 1
            total = integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]
            square = squares[y1, x1] - squares[y0, x1] - squares[y1, x0] + squares[y0, x0]
            spread = area * square - total * total
            sigma = math.sqrt(spread) if spread > 0 else 1.0
            passed = True
            for stage in range(stage_threshold.shape[0]):
                score = 0.0
                for tree in range(stage_first[stage], stage_first[stage + 1]):
                    first = tree_first_node[tree]
                    node = 0
                    while True:
                        index = first + node
                        f = node_feature[index]
                        value = 0.0
                        for r in range(feature_first[f], feature_first[f + 1]):
                            rx, ry = x + rects[r, 0], y + rects[r, 1]
                            rw, rh = rects[r, 2], rects[r, 3]
                            value += rect_weight[r] * (
                                integral[ry + rh, rx + rw] - integral[ry, rx + rw]
                                - integral[ry + rh, rx] + integral[ry, rx]
                            )
                        side = 0 if value < node_threshold[index] * sigma else 1
                        child = node_children[index, side]
                        if child <= 0:
                            score += leaves[tree_first_leaf[tree] - child]
                            break
                        node = child
                if score < stage_threshold[stage]:
                    passed = False
                    break
            if passed:
                hits.append((x, y))
    out = np.empty((len(hits), 2), dtype=np.int64)
    for i, (x, y) in enumerate(hits):
        out[i, 0], out[i, 1] = x, y
    return out


def detect(
    cascade: Cascade,
    gray: np.ndarray,
    *,
    scale_factor: float = 1.1,
    min_neighbours: int = 3,
    min_size: int = 0,
    max_size: int = 0,
) -> list[Box]:
    """Objects in a grayscale uint8 image: boxes (x, y, w, h) in its pixels, sorted.

    The image is scaled down by scale_factor per pyramid level; windows step 2 pixels on levels
    scaled by less than 2, else 1. Boxes found at fewer than min_neighbours + 1 windows are
    dropped; min_size / max_size (pixels, 0: no limit) bound the box width.
    """
    if gray.ndim != 2 or gray.dtype != np.uint8:
        raise ValueError(f"need a 2-D uint8 image, got {gray.dtype} {gray.shape}")
    if scale_factor <= 1:
        raise ValueError(f"scale_factor must be > 1, got {scale_factor}")
    width, height = cascade.window
    rows, cols = gray.shape
    hits: list[Box] = []
    factor = 1.0
    while cols / factor >= width and rows / factor >= height:
        box_w = round(width * factor)
        if max_size and box_w > max_size:
            break
        if box_w >= min_size:
            size = (round(cols / factor), round(rows / factor))
            level = gray if factor == 1.0 else cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
            integral, squares = cv2.integral2(level, sdepth=cv2.CV_64F, sqdepth=cv2.CV_64F)
            corners = _scan(
                integral, squares, width, height, 2 if factor < 2 else 1,
                cascade.stage_first, cascade.stage_threshold, cascade.tree_first_node,
                cascade.tree_first_leaf, cascade.node_children, cascade.node_feature,
                cascade.node_threshold, cascade.leaves, cascade.feature_first, cascade.rects,
                cascade.rect_weight,
            )
            box_h = round(height * factor)
            hits += [(round(x * factor), round(y * factor), box_w, box_h) for x, y in corners]
        factor *= scale_factor
    return group_boxes(hits, min_neighbours)


def _similar(a: Box, b: Box, eps: float) -> bool:
    delta = eps * (min(a[2], b[2]) + min(a[3], b[3])) / 2
    return (
        abs(a[0] - b[0]) <= delta
        and abs(a[1] - b[1]) <= delta
        and abs(a[0] + a[2] - b[0] - b[2]) <= delta
        and abs(a[1] + a[3] - b[1] - b[3]) <= delta
    )


def group_boxes(boxes: list[Box], min_neighbours: int, eps: float = 0.2) -> list[Box]:
    """Cluster similar boxes; keep the mean box of clusters with more than min_neighbours
    members that is not nested in a stronger cluster's box. Sorted output."""
    parent = list(range(len(boxes)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(boxes)):
        for j in range(i):
            if _similar(boxes[i], boxes[j], eps):
                parent[find(i)] = find(j)
    clusters: dict[int, list[Box]] = {}
    for i, box in enumerate(boxes):
        clusters.setdefault(find(i), []).append(box)
    means = [
        (tuple(round(float(v)) for v in np.mean(np.array(members), axis=0)), len(members))
        for members in clusters.values()
        if len(members) > min_neighbours
    ]
    kept = []
    for box, count in means:
        nested = any(
            other != box
            and other_count > max(3, count)
            and _inside(box, other, 0.2)
            for other, other_count in means
        )
        if not nested:
            kept.append(box)
    return sorted(kept)


def _inside(box: Box, outer: Box, margin: float) -> bool:
    dx, dy = round(outer[2] * margin), round(outer[3] * margin)
    return (
        box[0] >= outer[0] - dx
        and box[1] >= outer[1] - dy
        and box[0] + box[2] <= outer[0] + outer[2] + dx
        and box[1] + box[3] <= outer[1] + outer[3] + dy
    )
