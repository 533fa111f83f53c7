"""Named dimensions of a result's datasets: HDF5 dimension scales and ``xarray`` coordinates.

A runner stores plain arrays (``speed_0/pairs/3rd/force``, ``campbell/order_frequency`` ...).
This module says, for every axis of every dataset, which dimension it runs along, so that the
HDF5 writer can attach dimension scales (netCDF-4 conventions: ``xarray.open_datatree(path,
engine="h5netcdf")`` then gives named coordinates) and :meth:`drivenvh.api.Result.to_xarray`
builds the same tree in memory.

Rules, in order, for one axis of length ``n`` of a dataset in group ``G``:

1. the dataset's ``dims`` attribute, when the runner gives one (a list of names, one per axis);
2. a coordinate visible from ``G`` (in ``G`` or an ancestor group, nearest first) of length ``n``:
   a 1-D dataset named in :data:`COORDINATES`. Among coordinates of one length the earlier name
   wins and the others become data along it (``rpm`` along ``speed``; the tip-in ``engine_speed``
   series along ``time``). A coordinate name already taken by an ancestor group with another
   length (the run-up's block ``frequency_map/time`` below the run's ``time``) is data instead;
3. a list of labels in the dataset's attributes (``bodies``, ``pairs``, ``dofs``, ``elements``) of
   length ``n``: a label coordinate (``body``, ``pair``, ``dof``, ``element``) created in ``G``;
4. otherwise a dimension without coordinate values, ``dim_<n>``, shared by the datasets of
   ``G`` and its descendants that have an axis of that length.

Nothing here imports h5py or xarray at module level.
"""

from __future__ import annotations

import posixpath
from dataclasses import dataclass, field
from typing import Any

# 1-D datasets with these names are coordinates (dimension scales); earlier names win a tie of lengths
COORDINATES = ("time", "frequency", "crank_angle", "speed", "engine_speed", "orders", "order", "model_error",
               "firing_time", "rpm", "case")
LABEL_ATTRS = {"bodies": "body", "pairs": "pair", "dofs": "dof", "elements": "element"}   # labels -> dimension
DIM_MARK = "drivenvh_dimension"                       # attribute of datasets created only as dimensions
VIEW_MARK = "drivenvh_view"                           # attribute of groups repeating data in another layout


@dataclass
class DimensionPlan:
    """Dimension path per axis of each dataset, and the dimension datasets to create.

    Paths are relative to the command group (``"speed_0/time"``); the dimension *name* is the
    last component.
    """

    dims: dict[str, tuple[str, ...]] = field(default_factory=dict)
    coordinates: list[str] = field(default_factory=list)          # existing datasets that are scales
    labels: dict[str, list[str]] = field(default_factory=dict)    # new label coordinates
    plain: dict[str, int] = field(default_factory=dict)           # new dimensions without values


def _group(path: str) -> str:
    return posixpath.dirname(path)


def _ancestors(group: str) -> list[str]:
    """``"a/b"`` -> ``["a/b", "a", ""]``."""
    out = [group]
    while group:
        group = _group(group)
        out.append(group)
    return out


def _join(group: str, name: str) -> str:
    return f"{group}/{name}" if group else name


def plan_dimensions(shapes: dict[str, tuple[tuple[int, ...], dict[str, Any]]]) -> DimensionPlan:
    """The dimensions of every dataset, from ``path -> (shape, attrs)``.

    Parameters
    ----------
    shapes : dict
        Dataset path (relative to the command group) -> (shape, attributes). Scalars and
        compound tables are left without dimensions, except a 1-D table along ``case``. [-]

    Returns
    -------
    DimensionPlan
    """
    plan = DimensionPlan()
    by_group: dict[str, dict[str, int]] = {}                 # group -> {coordinate name: length}
    candidates = sorted((p for p, (s, _) in shapes.items()
                         if len(s) == 1 and posixpath.basename(p) in COORDINATES),
                        key=lambda p: (p.count("/"), COORDINATES.index(posixpath.basename(p))))
    for path in candidates:
        n = shapes[path][0][0]
        group = _group(path)
        taken = any(length == n for g in _ancestors(group) for length in by_group.get(g, {}).values())
        # a group below one with a coordinate of this name and another length cannot reuse the
        # name (xarray aligns a group with its parents' coordinates): it is data on its own axis
        shadows = any(posixpath.basename(path) in by_group.get(g, {}) for g in _ancestors(group)[1:])
        if not taken and not shadows:
            by_group.setdefault(group, {})[posixpath.basename(path)] = n
            plan.coordinates.append(path)
            plan.dims[path] = (path,)
    for path in sorted(shapes, key=lambda p: (p.count("/"), p)):
        if path in plan.dims:
            continue
        shape, attrs = shapes[path]
        if not shape:
            continue
        group = _group(path)
        explicit = attrs.get("dims")
        if explicit is not None and len(explicit) == len(shape):
            plan.dims[path] = tuple(_explicit(plan, shapes, group, str(name), n)
                                    for name, n in zip(explicit, shape, strict=True))
            continue
        used: list[str] = []
        for n in shape:
            used.append(_find(plan, by_group, group, n, attrs, used))
        plan.dims[path] = tuple(used)
    return plan


def restrict(plan: DimensionPlan, group: str) -> DimensionPlan:
    """The part of ``plan`` inside ``group`` (its paths below ``group/``), in the same order.

    Parameters
    ----------
    plan : DimensionPlan
        A plan of :func:`plan_dimensions`.
    group : str
        Group path relative to the command group. [-]
    """
    def inside(path: str) -> bool:
        return path.startswith(group + "/")

    return DimensionPlan(dims={p: d for p, d in plan.dims.items() if inside(p)},
                         coordinates=[p for p in plan.coordinates if inside(p)],
                         labels={p: v for p, v in plan.labels.items() if inside(p)},
                         plain={p: n for p, n in plan.plain.items() if inside(p)})


def outside(plan: DimensionPlan, groups: set[str]) -> DimensionPlan:
    """``plan`` without its parts inside ``groups`` (:func:`restrict`), in the same order.

    Parameters
    ----------
    plan : DimensionPlan
        A plan of :func:`plan_dimensions`.
    groups : set of str
        Group paths relative to the command group. [-]
    """
    def kept(path: str) -> bool:
        return not any(path.startswith(g + "/") for g in groups)

    return DimensionPlan(dims={p: d for p, d in plan.dims.items() if kept(p)},
                         coordinates=[p for p in plan.coordinates if kept(p)],
                         labels={p: v for p, v in plan.labels.items() if kept(p)},
                         plain={p: n for p, n in plan.plain.items() if kept(p)})


def _explicit(plan: DimensionPlan, shapes: dict[str, Any], group: str, name: str, n: int) -> str:
    """A runner-given dimension name: an existing coordinate of that name and length, or a new one."""
    for g in _ancestors(group):
        path = _join(g, name)
        if path in plan.coordinates and shapes[path][0][0] == n:
            return path
        if plan.plain.get(path) == n:
            return path
    path = _join(group, name)
    plan.plain[path] = n
    return path


def _find(plan: DimensionPlan, by_group: dict[str, dict[str, int]], group: str, n: int,
          attrs: dict[str, Any], used: list[str]) -> str:
    for g in _ancestors(group):
        for name in COORDINATES:
            path = _join(g, name)
            if by_group.get(g, {}).get(name) == n and path not in used:
                return path
    for key, dim_name in LABEL_ATTRS.items():
        labels = attrs.get(key)
        if labels is not None and not isinstance(labels, str) and len(labels) == n:
            labels = [str(v) for v in labels]
            for g in _ancestors(group):
                path = _join(g, dim_name)
                if plan.labels.get(path) == labels and path not in used:
                    return path
            path = _join(group, dim_name)
            if path not in plan.labels and path not in used:
                plan.labels[path] = labels
                return path
    for g in _ancestors(group):
        path = _join(g, f"dim_{n}")
        if plan.plain.get(path) == n and path not in used:
            return path
    names = {posixpath.basename(u) for u in used}
    path = _join(group, f"dim_{n}")
    k = 1
    while posixpath.basename(path) in names or (path in plan.plain and plan.plain[path] != n):
        path = _join(group, f"dim_{n}_{k}")       # a square array along two unnamed axes
        k += 1
    plan.plain[path] = n
    return path


# --------------------------------------------------------------------------------------------
# HDF5
# --------------------------------------------------------------------------------------------
NOT_A_VARIABLE = "This is a netCDF dimension but not a netCDF variable."   # netCDF-4 convention


def attach_scales(group: Any, plan: DimensionPlan) -> None:
    """Create the label and plain dimensions in ``group`` (h5py) and attach every dimension scale."""
    import h5py
    import numpy as np

    for path, labels in plan.labels.items():
        ds = group.create_dataset(path, data=np.array(labels, dtype=object), dtype=h5py.string_dtype())
        ds.attrs["units"] = "-"
        ds.attrs["description"] = f"labels of the {posixpath.basename(path)} dimension"
        ds.attrs[DIM_MARK] = np.bool_(True)
        ds.make_scale(posixpath.basename(path))
    for path, n in plan.plain.items():
        ds = group.create_dataset(path, shape=(n,), dtype=">f4")
        ds.attrs["units"] = "-"
        ds.attrs["description"] = "a dimension without coordinate values (netCDF-4 convention)"
        ds.attrs[DIM_MARK] = np.bool_(True)
        ds.make_scale(f"{NOT_A_VARIABLE}{n:10d}")
    scales: dict[str, Any] = {}             # dimension path -> its dataset id, looked up once
    for path in plan.coordinates:
        group[path].make_scale(posixpath.basename(path))
    for path, dims in plan.dims.items():
        if path in plan.coordinates:
            continue
        ds = group[path]
        for axis, dim in enumerate(dims):
            scale = scales.get(dim)
            if scale is None:
                scale = scales[dim] = group[dim].id
            h5py.h5ds.attach_scale(ds.id, scale, axis)      # what ds.dims[axis].attach_scale does


# --------------------------------------------------------------------------------------------
# xarray
# --------------------------------------------------------------------------------------------
def _attr_value(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return [str(v) for v in value]
    return value


def to_datatree(result: Any) -> Any:
    """An ``xarray.DataTree`` of a :class:`drivenvh.results.RunResult` (metrics as root attributes)."""
    import numpy as np
    import xarray as xr

    datasets = result.datasets
    tables = {p: d for p, d in datasets.items() if getattr(d.data, "dtype", None) is not None
              and d.data.dtype.names}
    plain = {p: d for p, d in datasets.items() if p not in tables}
    plan = plan_dimensions({p: (tuple(np.shape(d.data)), d.attrs) for p, d in plain.items()})
    nodes: dict[str, dict[str, Any]] = {}

    def node(group: str) -> dict[str, Any]:
        return nodes.setdefault(group, {"coords": {}, "vars": {}})

    for path, labels in plan.labels.items():
        node(_group(path))["coords"][posixpath.basename(path)] = (posixpath.basename(path), labels)
    for path, d in plain.items():
        if path not in plan.dims:          # scalars (strings) become attributes of their node
            node(_group(path)).setdefault("attrs", {})[posixpath.basename(path)] = _attr_value(
                d.data.item() if np.ndim(d.data) == 0 else d.data)
            continue
        dims = tuple(posixpath.basename(x) for x in plan.dims[path])
        attrs = {"units": d.units, "description": d.description}
        attrs.update({k: _attr_value(v) for k, v in d.attrs.items() if k != "dims"})
        target = "coords" if path in plan.coordinates else "vars"
        node(_group(path))[target][posixpath.basename(path)] = xr.Variable(dims, np.asarray(d.data), attrs)
    for path, d in tables.items():         # sweep tables: one variable per column, along case
        n = len(d.data)
        units = d.attrs.get("units") or [""] * len(d.data.dtype.names)
        group = path
        for name, unit in zip(d.data.dtype.names, units, strict=False):
            column = d.data[name]
            if column.dtype.kind in "OS":
                column = np.array([v.decode() if isinstance(v, bytes) else str(v) for v in column], dtype=object)
            target = "coords" if name == "case" else "vars"
            node(group)[target][name] = xr.Variable(("case",), column, {"units": unit})
        if "case" not in node(group)["coords"]:
            node(group)["coords"]["case"] = ("case", np.arange(n))
    for path, attrs in getattr(result, "group_attrs", {}).items():
        node(path).setdefault("attrs", {}).update({k: _attr_value(v) for k, v in attrs.items()})
    tree: dict[str, Any] = {}
    for group, parts in nodes.items():
        ds = xr.Dataset(data_vars=parts["vars"], coords=parts["coords"], attrs=parts.get("attrs", {}))
        tree["/" + group if group else "/"] = ds
    root = tree.get("/", xr.Dataset())
    root.attrs.update({"command": result.command, "success": int(result.success), "message": result.message})
    for name, metric in result.metrics.items():
        root.attrs[name] = metric.value if not isinstance(metric.value, bool) else int(metric.value)
        root.attrs[f"{name}.unit"] = metric.unit
    tree["/"] = root
    return xr.DataTree.from_dict(tree)
