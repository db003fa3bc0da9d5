"""The catalogue of the 21 shape descriptors: THE one place that defines them.

Each entry gives the key used in tables and by :func:`compute`, a readable
name, the unit, the formula, the reference, the axis convention and the
sampling it rests on.  The docs, the CSV units sidecar and the report read
these records; nothing else restates them.

Conventions shared by every entry
---------------------------------
* Lengths in mm (meshes in other units are converted on reading).
* ``V`` enclosed volume (mm^3), ``A`` surface area (mm^2), both exact for the
  polyhedron; ``V_h``, ``A_h`` of its convex hull.
* ``d_eq = (6 V / pi)^(1/3)`` equivalent-sphere diameter (mm).
* ``L >= I >= S``: edge lengths of the **minimum-volume oriented bounding box**
  (face-flush candidates on every hull facet, rotating calipers in the facet
  plane, Nelder-Mead polish; rotation invariant), the usual "long,
  intermediate, short" axes of Zingg (1935) and Blott & Pye (2008).  On
  rounded, blobby shapes the minimum is flat: boxes within 0.2 % of the
  least volume can differ by 1-2 % in L, so the axis ratios of such shapes
  move by ~1-2 % between mesh resolutions (0.02 % for I3/I1).
* ``I1 <= I2 <= I3``: principal moments of inertia of the solid at unit
  density, about its centroid (exact volume integrals).
* ``R_c`` radius of the exact minimum bounding sphere (MiniballCpp);
  ``r_ins`` radius of the largest inscribed sphere (shrinking-ball medial
  axis, exact-distance polish).
* Roughness Sq and Sa are heights above the **least-squares sphere**
  (:mod:`shapematters.descriptors.form`); roundness is Wadell's corner mean
  on the outline in the plane of maximum projection
  (:mod:`shapematters.descriptors.outline`).  Both have alternative
  definitions, kept under their names in :data:`METHODS` (today's texture
  Sq and 3-D crease roundness among them).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Descriptor:
    """One shape descriptor: how it is named, measured and cited."""

    key: str
    name: str
    unit: str  # "mm", "mm^-1" or "1" (dimensionless)
    formula: str
    reference: str
    axes: str = "none"
    sampling: str = "exact (polyhedral integrals)"
    paper_label: str | None = None  # label in the paper's Table 1, for the seven retained


DESCRIPTORS: tuple[Descriptor, ...] = (
    # -- the seven the paper retains -----------------------------------------------------------
    Descriptor(
        "sa_v", "surface-area-to-volume ratio", "mm^-1", "A / V",
        "Bahramiyarahmadi & Chalaturnyk (Shape matters), section 2.2",
        paper_label="SA/V ratio"),
    Descriptor(
        "zingg_c_a", "Zingg c/a (flatness-elongation) ratio", "1", "S / L",
        "Zingg (1935); Blott & Pye (2008)", axes="L >= I >= S of the minimum-volume OBB",
        paper_label="Zingg c/a ratio"),
    Descriptor(
        "moment_ratio", "principal moment ratio I3/I1", "1", "I3 / I1 (>= 1)",
        "Shape matters, section 2.2; principal moments of the solid",
        axes="principal axes of inertia, I1 <= I2 <= I3", paper_label="Moment ratio"),
    Descriptor(
        "rms_roughness", "RMS roughness Sq", "mm",
        "sqrt(sum_q w_q (h_q - hbar)^2 / sum_q w_q), h_q the signed distance of surface point q "
        "from the reference (default: the least-squares sphere; see METHODS), w_q its area",
        "ISO 25178-2 (Sq) about a least-squares reference form (ISO 12181-1)",
        sampling="three interior points per face (exact for quadratics), faces split to "
        "edges <= d_eq / 10", paper_label="RMS roughness"),
    Descriptor(
        "roundness", "Wadell roundness", "1",
        "(1/N) sum_i r_i / R_ins over the N corners of the outline (runs with radius of "
        "curvature < R_ins, the largest inscribed circle's radius; r_i the smallest radius), "
        "curvature smoothed over sigma = 0.3 D_o; 1 without corners (default; see METHODS)",
        "Wadell (1932); outline in the plane of maximum projection (Sneed & Folk 1958), "
        "Gaussian curvature scale space (Mokhtarian & Mackworth 1992)",
        axes="projection along S of the minimum-volume OBB (the L-I plane)",
        sampling="1024 equally spaced directions about the projected centroid",
        paper_label="Roundness R"),
    Descriptor(
        "concavity_depth", "depth of concavity", "mm",
        "max over surface samples of the distance to the convex hull boundary",
        "Shape matters, section 2.2",
        sampling="every vertex and face centroid (a lower bound within ~edge^2 / r)",
        paper_label="Depth of concavity"),
    Descriptor(
        "angularity_index", "Masad angularity index AI (radius method)", "1",
        "mean over directions u of |R(u) - R_E(u)| / R_E(u); R_E of the ellipsoid with the "
        "same centroid and second moments (semi-axes sqrt(5 lambda_k / V))",
        "Masad, Olcott, White & Tashman (2001)",
        axes="principal axes of the second-moment tensor",
        sampling="'vertices' (default): mesh vertices, equal weight, as the paper's STL; "
        "'uniform': uniform in solid angle (face centroids, exact triangle solid angles)",
        paper_label="Angularity index AI"),
    # -- the other fourteen ----------------------------------------------------------------------
    Descriptor(
        "wadell_sphericity", "Wadell true sphericity", "1",
        "pi^(1/3) (6 V)^(2/3) / A", "Wadell (1935)"),
    Descriptor(
        "circumscribed_sphericity", "circumscribed-sphere sphericity", "1",
        "d_eq / (2 R_c)", "Riley (1941); Blott & Pye (2008)",
        sampling="exact minimum bounding sphere (MiniballCpp)"),
    Descriptor(
        "inscribed_sphericity", "Riley inscribed-circumscribed sphericity", "1",
        "sqrt(r_ins / R_c)", "Riley (1941)",
        sampling="largest inscribed sphere: shrinking balls on 6 000 area-uniform samples, "
        "polished, exact final distance"),
    Descriptor(
        "krumbein_sphericity", "Krumbein intercept sphericity", "1",
        "(I S / L^2)^(1/3)", "Krumbein (1941)", axes="L >= I >= S of the minimum-volume OBB"),
    Descriptor(
        "sneed_folk_sphericity", "Sneed-Folk maximum projection sphericity", "1",
        "(S^2 / (L I))^(1/3)", "Sneed & Folk (1958)", axes="L >= I >= S of the minimum-volume OBB"),
    Descriptor(
        "corey_shape_factor", "Corey shape factor", "1",
        "S / sqrt(L I)", "Corey (1949)", axes="L >= I >= S of the minimum-volume OBB"),
    Descriptor(
        "zingg_i_l", "Zingg elongation ratio I/L", "1", "I / L", "Zingg (1935)",
        axes="L >= I >= S of the minimum-volume OBB"),
    Descriptor(
        "zingg_s_i", "Zingg flatness ratio S/I", "1", "S / I", "Zingg (1935)",
        axes="L >= I >= S of the minimum-volume OBB"),
    Descriptor(
        "convexity", "convexity (solidity)", "1", "V / V_h", "e.g. Angelidakis et al. (2021)"),
    Descriptor(
        "area_convexity", "area convexity", "1",
        "A_h / A (usually <= 1; can exceed 1 when the body's shadows are non-convex)",
        "e.g. Angelidakis et al. (2021)"),
    Descriptor(
        "moment_ratio_i2_i1", "principal moment ratio I2/I1", "1", "I2 / I1 (>= 1)",
        "principal moments of the solid", axes="principal axes of inertia, I1 <= I2 <= I3"),
    Descriptor(
        "orientation_anisotropy", "surface-orientation anisotropy", "1",
        "1 - t_min / t_max, t eigenvalues of sum_f A_f n_f n_f^T / A",
        "fabric tensor of surface normals (Kanatani 1984)",
        sampling="every face, weighted by area"),
    Descriptor(
        "fractal_dimension", "correlation dimension of the surface", "1",
        "slope of log C(r) vs log r over r = 0.08-0.32 d_eq, C(r) the fraction of pairs of "
        "surface samples closer than r (2 for a sphere, exactly)",
        "Grassberger & Procaccia (1983); chosen over box counting because it is rotation "
        "invariant (box counting depends on the grid's orientation)",
        sampling="3 000 area-uniform surface samples, fixed seed"),
    Descriptor(
        "mean_roughness_sa", "mean absolute roughness Sa", "mm",
        "sum_q w_q |h_q - hbar| / sum_q w_q (the heights of Sq, same reference)",
        "ISO 25178-2 (Sa)", sampling="as rms_roughness"),
)

#: Bumped whenever a default definition changes what a descriptor measures; the
#: descriptor table's sidecar records it, so a stale table is recomputed.
DEFINITIONS_VERSION = "2"

#: The seven descriptors the paper retains after its correlation screen, in its order.
RETAINED: tuple[str, ...] = tuple(d.key for d in DESCRIPTORS[:7])

#: key -> Descriptor
BY_KEY: dict[str, Descriptor] = {d.key: d for d in DESCRIPTORS}

#: key -> unit, as written to the CSV units sidecar
UNITS: dict[str, str] = {d.key: d.unit for d in DESCRIPTORS}

#: keys with a length dimension: scaling the mesh by s multiplies them by s
#: (``sa_v`` by 1/s); every other descriptor is dimensionless and scale invariant.
LENGTH_KEYS: tuple[str, ...] = tuple(d.key for d in DESCRIPTORS if d.unit == "mm")
INVERSE_LENGTH_KEYS: tuple[str, ...] = tuple(d.key for d in DESCRIPTORS if d.unit == "mm^-1")

#: Descriptors with more than one definition: key -> {method: (definition, reference)},
#: the default first.  ``compute(roughness=..., roundness=...)`` picks one; the
#: defaults are the definitions whose magnitudes are the paper's (docs/decisions.md,
#: "Roughness and roundness"); ``benchmarks/table1_definitions.py`` scores every
#: definition against the paper's Table 1.
METHODS: dict[str, dict[str, tuple[str, str]]] = {
    "rms_roughness": {
        "sphere": (
            "heights: distance from the least-squares sphere of the surface (centre and radius "
            "minimising the area-weighted squared radial residuals), so form (elongation, "
            "flatness) counts with relief; a sphere scores 0; the D20 x H10 disk 1.58 mm, "
            "the paper's magnitude (1.32 +- 0.41 mm)",
            "ISO 25178-2 (Sq) on the form-removed surface; least-squares reference feature as "
            "ISO 12181-1"),
        "ellipsoid": (
            "heights: signed distance from the equivalent (Legendre) ellipsoid, the ellipsoid "
            "with the body's centroid and second moments (semi-axes sqrt(5 lambda_k / V)); "
            "mean removed; a sphere or an ellipsoid scores 0",
            "ISO 25178-2 on the form-removed surface; Eberly (2013) for the closest points"),
        "texture": (
            "heights: vertex offsets from a feature-preserving smoothed surface (normals "
            "diffused over ell = 0.1 d_eq, not across creases > 45 degrees, integrated to "
            "heights); texture below ~2 pi ell only; a prism (the disk) scores 0",
            "ISO 25178-2 (Sq); bilateral-type normal filtering (Zheng et al. 2011)"),
    },
    "roundness": {
        "outline": (
            "Wadell's mean over corners of r_i / R_ins on the outline in the plane of maximum "
            "projection, its curvature smoothed by a Gaussian of sigma = 0.3 D_o along the arc "
            "(D_o the diameter of the outline's area): a corner is a maximal run with radius "
            "of curvature < R_ins, r_i its smallest radius, R_ins the largest inscribed "
            "circle; 1 without corners (a sphere, the disk seen face-on).  At this scale only "
            "corners sharp against the whole outline count: the paper's 0.97 +- 0.03 (0.87-1.00)",
            "Wadell (1932); maximum projection (Sneed & Folk 1958); curvature scale space "
            "(Mokhtarian & Mackworth 1992)"),
        "outline_chart": (
            "the same at sigma = 0.05 D_o, the scale of chart and image practice (comparable "
            "to the LOESS span 0.07 of Zheng & Hryciw 2015)",
            "Wadell (1932); Krumbein (1941); Zheng & Hryciw (2015)"),
        "crease": (
            "3-D: sum_c m_c / kappa1_c / (r_ins sum_c m_c) over the vertices of the texture "
            "reference surface with kappa1 > 1/r_ins, convex creases > 45 degrees counting "
            "radius 0 (a disk's rim scores 0); 1 without corners",
            "Wadell (1932); 3-D form after Zhou et al. (2018)"),
    },
}

if len(DESCRIPTORS) != 21 or len(BY_KEY) != 21:  # pragma: no cover - catalogue invariant
    raise RuntimeError("the descriptor catalogue must hold 21 distinct keys")


def describe() -> str:
    """The catalogue as a Markdown table (for the README and the report)."""
    lines = ["| key | name | unit | formula | axes | sampling | reference |",
             "|---|---|---|---|---|---|---|"]
    for d in DESCRIPTORS:
        lines.append(f"| `{d.key}` | {d.name} | {d.unit} | {d.formula} | {d.axes} | "
                     f"{d.sampling} | {d.reference} |")
    return "\n".join(lines)


def describe_methods() -> str:
    """The alternative definitions as a Markdown table (default first)."""
    lines = ["| descriptor | method | definition | reference |", "|---|---|---|---|"]
    for key, methods in METHODS.items():
        for k, (name, (definition, reference)) in enumerate(methods.items()):
            label = f"`{name}`" + (" (default)" if k == 0 else "")
            lines.append(f"| `{key}` | {label} | {definition} | {reference} |")
    return "\n".join(lines)
