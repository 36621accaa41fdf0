"""Fast evaluation of every monitored joint's ε_exp model in one compiled call.

Every model family is ε_exp,j(x) = b_j + w_j·x + Σ_trees leaf(x): ``bias`` has only b, ``linear`` b and
w, ``tree``/``xgboost`` b (XGBoost's base score) and trees, ``linear+xgboost`` all three, ``raw`` none.
The trees of all joints are flattened from XGBoost's own JSON dump into one set of arrays whose split
features index the *union* feature row the runtime plugin builds once per step, so a step is one numba
call (a few µs for 4 joints) instead of one ``Booster.inplace_predict`` per joint (0.2–0.5 ms each).

Parity with XGBoost: it stores thresholds as float32 and compares the float32 feature against them
(``x < threshold`` goes left, NaN follows ``default_left``); we do the same, and sum the leaves in
float64, which differs from XGBoost's float32 sum by far less than 1e-6 rad.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
import xgboost as xgb

from taskqp.errors import TaskqpError


@dataclass(frozen=True)
class Forest:
    """One joint's trees as flat arrays (node indices global to the forest)."""

    roots: np.ndarray  # int64 (trees,)
    feature: np.ndarray  # int64 (nodes,), index into the model's own feature list
    threshold: np.ndarray  # float32 (nodes,)
    left: np.ndarray  # int64 (nodes,), −1 at a leaf
    right: np.ndarray  # int64 (nodes,)
    default_left: np.ndarray  # bool (nodes,), where a NaN goes
    value: np.ndarray  # float64 (nodes,), the leaf value (meaningful at leaves)
    base_score: float  # rad

    @classmethod
    def empty(cls) -> Forest:
        i, f = np.zeros(0, np.int64), np.zeros(0)
        return cls(i, i, np.zeros(0, np.float32), i, i, np.zeros(0, bool), f, 0.0)


def _base_score(text: str) -> float:
    """XGBoost ≥ 3 writes the base score as a vector, "[1.2E-2]"; older versions as "1.2E-2"."""
    values = json.loads(text) if text.startswith("[") else [float(text)]
    if len(values) != 1:
        raise TaskqpError(f"expected a single-target model, got {len(values)} base scores")
    return float(values[0])


def flatten(booster: xgb.Booster) -> Forest:
    """The trees of a single-output regression booster, in XGBoost's own semantics."""
    learner = json.loads(booster.save_raw("json"))["learner"]
    model = learner["gradient_booster"]
    if model.get("name") != "gbtree":
        raise TaskqpError(f"only gbtree boosters can be flattened, got {model.get('name')!r}")
    trees = model["model"]["trees"]
    roots, feature, threshold, left, right, default_left, value = [], [], [], [], [], [], []
    offset = 0
    for tree in trees:
        if any(tree["split_type"]):
            raise TaskqpError("categorical splits are not supported")
        n = len(tree["left_children"])
        lc, rc = np.asarray(tree["left_children"], np.int64), np.asarray(tree["right_children"], np.int64)
        roots.append(offset)
        feature.append(np.asarray(tree["split_indices"], np.int64))
        threshold.append(np.asarray(tree["split_conditions"], np.float32))
        left.append(np.where(lc >= 0, lc + offset, -1))
        right.append(np.where(rc >= 0, rc + offset, -1))
        default_left.append(np.asarray(tree["default_left"], bool))
        value.append(np.asarray(tree["split_conditions"], np.float32).astype(np.float64))  # leaves' weight
        offset += n
    if not trees:
        return Forest.empty()
    return Forest(
        np.asarray(roots, np.int64),
        np.concatenate(feature),
        np.concatenate(threshold),
        np.concatenate(left),
        np.concatenate(right),
        np.concatenate(default_left),
        np.concatenate(value),
        _base_score(learner["learner_model_param"]["base_score"]),
    )


@numba.njit(cache=True, nogil=True)
def _eval(x, tree_ptr, roots, feature, threshold, left, right, default_left, value, out):
    """out[j] += Σ over joint j's trees (tree_ptr[j]:tree_ptr[j+1] in ``roots``) of its leaf at x."""
    for j in range(out.shape[0]):
        acc = 0.0
        for t in range(tree_ptr[j], tree_ptr[j + 1]):
            node = roots[t]
            while left[node] >= 0:
                v = x[feature[node]]
                if np.isnan(v):
                    node = left[node] if default_left[node] else right[node]
                elif np.float32(v) < threshold[node]:
                    node = left[node]
                else:
                    node = right[node]
            acc += value[node]
        out[j] += acc


@numba.njit(cache=True, nogil=True)
def _eval_rows(X, tree_ptr, roots, feature, threshold, left, right, default_left, value, out):
    for i in range(X.shape[0]):
        _eval(X[i], tree_ptr, roots, feature, threshold, left, right, default_left, value, out[i])


class JointModels:
    """ε_exp for several joints from one union feature row: b + W x + trees(x), rad."""

    def __init__(
        self,
        feature_names: Sequence[str],
        models: Sequence[tuple[Sequence[str], np.ndarray | None, float, Forest | None]],
    ) -> None:
        """``models``: per joint (its feature names, linear coefficients or None, intercept, forest or
        None); each name must be in ``feature_names``, the union row's order."""
        self.feature_names = tuple(feature_names)
        index = {n: i for i, n in enumerate(self.feature_names)}
        nj, nf = len(models), len(self.feature_names)
        self.intercept = np.zeros(nj)
        self.weights = np.zeros((nj, nf))
        forests: list[Forest] = []
        for j, (names, coef, intercept, forest) in enumerate(models):
            cols = np.array([index[n] for n in names], dtype=np.int64)
            self.intercept[j] = intercept
            if coef is not None:
                self.weights[j, cols] = coef
            if forest is not None:
                self.intercept[j] += forest.base_score
                forest = Forest(
                    forest.roots,
                    cols[forest.feature] if len(cols) else forest.feature,
                    forest.threshold,
                    forest.left,
                    forest.right,
                    forest.default_left,
                    forest.value,
                    forest.base_score,
                )
            forests.append(forest or Forest.empty())
        self.has_linear = bool(np.any(self.weights))
        # Concatenate the joints' forests: node and root indices shifted by what precedes them.
        node_offsets = np.cumsum([0] + [len(f.feature) for f in forests])
        self.tree_ptr = np.cumsum([0] + [len(f.roots) for f in forests]).astype(np.int64)
        self.roots = np.concatenate([f.roots + o for f, o in zip(forests, node_offsets, strict=False)])
        self.feature = np.concatenate([f.feature for f in forests])
        self.threshold = np.concatenate([f.threshold for f in forests])
        self.left = np.concatenate(
            [np.where(f.left >= 0, f.left + o, -1) for f, o in zip(forests, node_offsets, strict=False)]
        )
        self.right = np.concatenate(
            [np.where(f.right >= 0, f.right + o, -1) for f, o in zip(forests, node_offsets, strict=False)]
        )
        self.default_left = np.concatenate([f.default_left for f in forests])
        self.value = np.concatenate([f.value for f in forests])
        self._arrays = (
            self.tree_ptr,
            self.roots.astype(np.int64),
            self.feature.astype(np.int64),
            self.threshold.astype(np.float32),
            self.left.astype(np.int64),
            self.right.astype(np.int64),
            self.default_left.astype(np.bool_),
            self.value.astype(np.float64),
        )
        self._out = np.zeros(nj)

    @property
    def joints(self) -> int:
        return len(self.intercept)

    def predict_row(self, x: np.ndarray) -> np.ndarray:
        """ε_exp (rad) for one union feature row (float64); returns a new array."""
        out = self.intercept.copy()
        if self.has_linear:
            out += self.weights @ x
        _eval(x, *self._arrays, out)
        return out

    def predict(self, X: np.ndarray) -> np.ndarray:
        """ε_exp (rad), rows × joints, for a feature matrix in the union order."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        out = np.tile(self.intercept, (X.shape[0], 1))
        if self.has_linear:
            out += X @ self.weights.T
        _eval_rows(X, *self._arrays, out)
        return out
