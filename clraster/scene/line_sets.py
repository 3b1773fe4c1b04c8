"""VRML 1.0 IndexedLineSet and PointSet as Scene lines and points.

The builder records each line set and point set with its traversal state (the current
Coordinate3, Normal, Material, bindings, transform and lights) and turns them into arrays
here, after its triangles: every segment end and every point is a vertex of its own, in
world space, with its material and normal.  VRML 1.0 draws them lit only when the state has
the normals its NormalBinding asks for; otherwise (no Normal node, too few normals, an index
past them) they take the material's diffuse colour unlit.

Bindings of an IndexedLineSet: PER_PART binds per segment, PER_FACE per polyline (a run of
coordIndex between -1s with at least one index), PER_VERTEX per vertex by its coordIndex value (as
IndexedFaceSet), the _INDEXED forms through materialIndex / normalIndex (a default [-1]
index list falls back to OVERALL for materials, to coordIndex for per-vertex normals);
DEFAULT is OVERALL for materials and PER_VERTEX_INDEXED for normals.  Of a PointSet: every
binding but OVERALL (and DEFAULT for materials) binds per point, entry startIndex + i."""
import numpy as np

from .. import math3d
from ..errors import quote
from .bindings import index_list

_PER_PART = ("PER_PART", "PER_PART_INDEXED")
_PER_FACE = ("PER_FACE", "PER_FACE_INDEXED")
_PER_VERTEX = ("PER_VERTEX", "PER_VERTEX_INDEXED")


def _coord_index(fields):
    """An IndexedLineSet's coordIndex as int64 (the field's default, [0], where absent)."""
    return index_list(fields, "coordIndex")[0] if "coordIndex" in fields else \
        np.array([0], np.int64)


def _coords_ok(world):
    ok = np.abs(world) <= math3d.MAX_COORDINATE           # False for NaN too
    return ok[:, 0] & ok[:, 1] & ok[:, 2]


def line_point_bound(node, st):
    """Upper bound of the primitives an IndexedLineSet or PointSet adds under state ``st``
    (counted in the triangle budget)."""
    if (node.is_a or node.type) == "IndexedLineSet":
        ci = node.fields.get("coordIndex")
        return 1 if ci is None else len(ci)
    start, num = _point_range(node)
    left = max(0, len(st.coords) - start)
    return left if num < 0 else min(num, left)


def _point_range(node):
    """(startIndex, numPoints) as ints (numPoints -1: all from startIndex on)."""
    def whole(name, default):
        v = node.fields.get(name, default)
        try:
            v = float(v)
        except (TypeError, ValueError):
            return default
        return int(v) if np.isfinite(v) and abs(v) < 2**62 else default
    return max(whole("startIndex", 0), 0), whole("numPoints", -1)


class LineSetBuilder:
    """Builds the lines and points of a VRML builder's records (``builder`` gives the
    materials, light masks and the warning log)."""

    def __init__(self, builder):
        self.b = builder

    def parts(self, records):
        """:meth:`part` of every (node, state) of ``records`` that draws something, in
        order: runs of line sets drawn in one material, unlit (one material entry or an
        OVERALL binding, no Normal node: wireframes, as exporters write them by the
        thousand) as one part each, built together (see :meth:`_plain_line_sets`); the
        others one by one."""
        out, run = [], []
        for node, st in records:
            if (node.is_a or node.type) == "IndexedLineSet" and self._plain(st):
                run.append((node, st))
                continue
            if run:
                out.extend(self._plain_line_sets(run))
                run = []
            p = self.part(node, st)
            if p is not None:
                out.append(p)
        if run:
            out.extend(self._plain_line_sets(run))
        return out

    def _plain(self, st):
        """Whether a line set under ``st`` takes one material for all its ends and is drawn
        unlit, what :meth:`_plain_line_sets` builds."""
        return (st.normals is None or len(st.normals) == 0) and (
            st.material_binding in ("DEFAULT", "OVERALL")
            or self.b.material_count(st.material) == 1)

    def _plain_line_sets(self, records):
        """:meth:`part` of a run of line sets :meth:`_plain` takes, as one part (a list of
        at most one): their coordIndex lists joined, each closed by a -1, so that segments
        and bad indices are found for all at once, their points moved by
        math3d.transform_point_sets (bit for bit each shape's transform_points), and each
        shape's warnings given in the order :meth:`part` gives them, shape by shape."""
        if len(records) == 1:
            p = self.part(*records[0])
            return [] if p is None else [p]
        cis = [_coord_index(node.fields) for node, _ in records]
        coords = [st.coords for _, st in records]
        n_co = np.fromiter(map(len, coords), np.int64, len(records))
        n_ci = np.fromiter(map(len, cis), np.int64, len(records)) + 1     # and its -1
        rec_of = np.repeat(np.arange(len(records)), n_ci)
        ci = np.full(int(n_ci.sum()), -1, np.int64)
        closed = np.cumsum(n_ci) - 1                                       # each shape's -1
        entry = np.ones(len(ci), bool)
        entry[closed] = False
        ci[entry] = np.concatenate(cis) if len(ci) > len(records) else ci[entry]
        bad = entry & ((ci >= n_co[rec_of]) | (ci < -1))
        valid = entry & (ci >= 0) & ~bad
        a = np.flatnonzero(valid[:-1] & valid[1:])         # segment k: entries a, a + 1
        seg_rec = rec_of[a]
        co_off = np.cumsum(n_co) - n_co
        coord = ci[np.stack([a, a + 1], axis=1)] + co_off[seg_rec][:, None]
        worlds = math3d.transform_point_sets(coords, [st.matrix for _, st in records])
        world = np.concatenate(worlds) if worlds else np.zeros((0, 3))
        ok = _coords_ok(world)[coord].all(axis=1) if len(coord) else np.ones(0, bool)
        n_seg = np.bincount(seg_rec, minlength=len(records))
        dropped = np.bincount(seg_rec[~ok], minlength=len(records))
        bad_at = np.flatnonzero(bad)
        first_bad = {}
        for k in bad_at.tolist():                           # each shape's first bad index
            first_bad.setdefault(int(rec_of[k]), int(ci[k]))
        for r, (node, st) in enumerate(records):           # the warnings part() gives
            where = f"{node.filename}:{node.line}"
            self._warn_untextured(node, st)
            if r in first_bad:
                self._warn_line_index(where, first_bad[r], int(n_co[r]))
            if n_seg[r] and dropped[r]:
                self._warn_dropped(where, "lines", int(dropped[r]), "segments")
        keep = np.flatnonzero(ok)
        if len(keep) == 0:
            return []
        coord, seg_rec = coord[keep], seg_rec[keep]
        # scene materials in the shapes' order, of those that draw a segment (as part())
        mats = np.zeros(len(records), np.int64)
        for r in np.unique(seg_rec).tolist():
            mats[r] = self.b._material(records[r][1].material, 0)
        corner_mat = np.repeat(mats[seg_rec], 2)
        n_v = 2 * len(coord)
        masks = np.array([self.b._light_mask(st) for _, st in records], np.uint64)
        branches = np.array([st.branch for _, st in records], np.int32)
        return [dict(kind="line", positions=world[coord.reshape(-1)],
                     normals=np.zeros((n_v, 3)), vertex_material=corner_mat,
                     prims=np.arange(n_v).reshape(-1, 2), prim_material=corner_mat[::2],
                     lit=np.zeros(n_v // 2, bool), mask=masks[seg_rec],
                     branch=branches[seg_rec])]

    def part(self, node, st):
        """One IndexedLineSet or PointSet as a dict of arrays (positions, normals,
        vertex_material, prims, prim_material, lit, mask, kind), or None when it draws
        nothing.  Lines and points are drawn untextured (a warning says so)."""
        kind = node.is_a or node.type
        self._warn_untextured(node, st)
        if kind == "IndexedLineSet":
            return self._line_set(node, st)
        return self._point_set(node, st)

    # -- IndexedLineSet ------------------------------------------------------------------
    def _line_set(self, node, st):
        where = f"{node.filename}:{node.line}"
        f = node.fields
        ci = _coord_index(f)
        n_co = len(st.coords)
        bad = (ci >= n_co) | (ci < -1)
        if bad.any():
            self._warn_line_index(where, int(ci[bad][0]), n_co)
        valid = (ci >= 0) & ~bad
        # polyline number of every entry: runs of valid indices, numbered from 0
        starts = valid & ~np.r_[False, valid[:-1]]
        poly = np.cumsum(starts) - 1
        a = np.flatnonzero(valid[:-1] & valid[1:])         # segment k: entries a, a + 1
        if len(a) == 0:
            return None
        corners = np.stack([a, a + 1], axis=1)             # (L, 2) into coordIndex
        seg = np.arange(len(a))
        seg_poly = poly[a]
        coord = ci[corners]                                 # (L, 2) coordinate indices
        world = math3d.transform_points(st.matrix, st.coords)
        ok = _coords_ok(world)[coord].all(axis=1)
        if not ok.all():
            self._warn_dropped(where, "lines", int((~ok).sum()), "segments")
            keep = np.flatnonzero(ok)
            if len(keep) == 0:
                return None
            corners, seg, seg_poly, coord = corners[keep], seg[keep], seg_poly[keep], coord[keep]
        mat = self._line_materials(f, st, corners, seg, seg_poly, coord)
        normals = self._line_normals(f, st, corners, seg, seg_poly, coord, where)
        return self._finish("line", world[coord.reshape(-1)], normals, mat, st)

    def _line_materials(self, f, st, corners, seg, seg_poly, coord):
        """(L, 2) scene material of each segment end, by the MaterialBinding."""
        binding = st.material_binding
        n_mat = self.b.material_count(st.material)
        mi, mi_given = index_list(f, "materialIndex")
        pick = np.zeros(corners.shape, np.int64)
        if n_mat > 1:
            if binding == "PER_PART":
                pick = np.repeat(seg[:, None], 2, axis=1)
            elif binding == "PER_FACE":
                pick = np.repeat(seg_poly[:, None], 2, axis=1)
            elif binding == "PER_VERTEX":
                pick = coord
            elif mi_given and binding == "PER_PART_INDEXED":
                pick = np.repeat(mi[np.minimum(seg, len(mi) - 1)][:, None], 2, axis=1)
            elif mi_given and binding == "PER_FACE_INDEXED":
                pick = np.repeat(mi[np.minimum(seg_poly, len(mi) - 1)][:, None], 2, axis=1)
            elif mi_given and binding == "PER_VERTEX_INDEXED":
                pick = mi[np.minimum(corners, len(mi) - 1)]
        return self._scene_materials(st, np.clip(pick, 0, n_mat - 1))

    def _line_normals(self, f, st, corners, seg, seg_poly, coord, where):
        """(2L, 3) world normals of the segment ends, or None: drawn unlit."""
        if st.normals is None or len(st.normals) == 0:
            return None
        nb = st.normal_binding
        ni, ni_given = index_list(f, "normalIndex")
        if nb in ("DEFAULT", "PER_VERTEX_INDEXED"):
            sel = ni[np.minimum(corners, len(ni) - 1)] if ni_given else coord
        elif nb == "PER_VERTEX":
            sel = coord
        elif nb in _PER_PART:
            sel = ni[np.minimum(seg, len(ni) - 1)] if nb != "PER_PART" and ni_given else seg
            sel = np.repeat(sel[:, None], 2, axis=1)
        elif nb in _PER_FACE:
            sel = (ni[np.minimum(seg_poly, len(ni) - 1)] if nb != "PER_FACE" and ni_given
                   else seg_poly)
            sel = np.repeat(sel[:, None], 2, axis=1)
        else:                                              # OVERALL
            sel = np.zeros(corners.shape, np.int64)
        return self._given_normals(st, sel.reshape(-1), "IndexedLineSet", where)

    # -- PointSet ------------------------------------------------------------------------
    def _point_set(self, node, st):
        where = f"{node.filename}:{node.line}"
        start, num = _point_range(node)
        n_co = len(st.coords)
        end = n_co if num < 0 else start + num
        if end > n_co:
            self.b.log.warn("pointset", f"{where}: PointSet startIndex {start} numPoints "
                            f"{num} past the {n_co} points; those that exist are drawn")
            end = n_co
        idx = np.arange(start, max(end, start), dtype=np.int64)
        if len(idx) == 0:
            return None
        world = math3d.transform_points(st.matrix, st.coords[idx])
        ok = _coords_ok(world)
        if not ok.all():
            self._warn_dropped(where, "points", int((~ok).sum()), "points")
            idx, world = idx[ok], world[ok]
            if len(idx) == 0:
                return None
        n_mat = self.b.material_count(st.material)
        per_point = st.material_binding not in ("DEFAULT", "OVERALL")
        pick = np.clip(idx, 0, n_mat - 1) if per_point and n_mat > 1 else np.zeros_like(idx)
        mat = self._scene_materials(st, pick)
        normals = None
        if st.normals is not None and len(st.normals):
            sel = idx if st.normal_binding != "OVERALL" else np.zeros_like(idx)
            normals = self._given_normals(st, sel, "PointSet", where)
        return self._finish("point", world, normals, mat, st)

    # -- shared --------------------------------------------------------------------------
    def _warn_untextured(self, node, st):
        if st.texture >= 0:
            kind = node.is_a or node.type
            self.b.log.warn(("untextured", kind), f"{node.filename}:{node.line}: {kind} is "
                            "drawn without the current texture")

    def _warn_line_index(self, where, index, n_co):
        self.b.log.warn("lineindex", f"{where}: IndexedLineSet coordIndex {index} out of "
                        f"range (there are {n_co} points); its segments skipped")

    def _warn_dropped(self, where, kind, count, what):
        self.b.log.warn(("nonfinite", kind), f"{where}: coordinates that are NaN, infinite "
                        f"or beyond {math3d.MAX_COORDINATE:g}; {count} {what} dropped")

    def _scene_materials(self, st, pick):
        """Scene material ids of the Material node's entries ``pick`` (any shape)."""
        ids = {int(m): self.b._material(st.material, int(m)) for m in np.unique(pick)}
        lut = np.zeros(int(pick.max()) + 1, np.int64)
        for k, v in ids.items():
            lut[k] = v
        return lut[pick]

    def _given_normals(self, st, sel, kind, where):
        """World normals st.normals[sel], or None (unlit) when there are not enough of them
        or they are not finite, with a warning."""
        n = len(st.normals)
        if sel.min() < 0 or sel.max() >= n:
            self.b.log.warn(("line-normals", kind), f"{where}: {kind} asks for normal "
                            f"{int(sel.max())} of {n} (NormalBinding "
                            f"{quote(st.normal_binding)}); drawn unlit")
            return None
        normals = math3d.transform_normals(st.matrix, st.normals[sel])
        if not np.isfinite(normals).all():
            self.b.log.warn(("line-normals", kind), f"{where}: {kind} normals that are NaN "
                            "or infinite; drawn unlit")
            return None
        return normals

    def _finish(self, kind, positions, normals, corner_mat, st):
        n_v = len(positions)
        lit = normals is not None
        per = 2 if kind == "line" else 1
        corner_mat = corner_mat.reshape(-1)
        return dict(kind=kind, positions=positions,
                    normals=normals if lit else np.zeros((n_v, 3)),
                    vertex_material=corner_mat,
                    prims=np.arange(n_v).reshape(-1, per) if per == 2 else np.arange(n_v),
                    prim_material=corner_mat[::per], lit=np.full(n_v // per, lit),
                    mask=np.full(n_v // per, self.b._light_mask(st), np.uint64),
                    branch=np.full(n_v // per, st.branch, np.int32))


def join_lines_points(parts, n_vertices):
    """The Scene arrays of ``parts`` (from :meth:`LineSetBuilder.part`, traversal order)
    with vertex indices from ``n_vertices`` on (their vertices follow the triangles')."""
    out = {}
    offset = n_vertices
    for p in parts:
        p["first"] = offset
        offset += len(p["positions"])
    out["positions"] = np.concatenate([p["positions"] for p in parts])
    out["normals"] = np.concatenate([p["normals"] for p in parts])
    out["vertex_material"] = np.concatenate([p["vertex_material"] for p in parts])
    for kind, width in (("line", (-1, 2)), ("point", (-1,))):
        mine = [p for p in parts if p["kind"] == kind]
        out[f"{kind}s"] = (np.concatenate([p["prims"] + p["first"] for p in mine])
                           if mine else np.zeros((0, 2) if kind == "line" else 0,
                                                 np.int64)).reshape(width)
        out[f"{kind}_material"] = np.concatenate(
            [p["prim_material"] for p in mine] + [np.zeros(0, np.int64)])
        out[f"{kind}_lit"] = np.concatenate([p["lit"] for p in mine] + [np.zeros(0, bool)])
        out[f"{kind}_mask"] = np.concatenate([p["mask"] for p in mine]
                                             + [np.zeros(0, np.uint64)])
        out[f"{kind}_branch"] = np.concatenate([p["branch"] for p in mine]
                                               + [np.zeros(0, np.int32)])
    return out
