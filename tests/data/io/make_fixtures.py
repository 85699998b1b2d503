"""Writes the real-format fixtures of tests/data/io/ (and the 600-hole example of instances/real/).

Run from the repository root: ``PYTHONPATH=. python3 tests/data/io/make_fixtures.py``. The files are
committed; this script says how they were made. The small pattern ``real_*`` is 24 holes in 4
staggered rows (3.6 m spacing, 3.0 m burden, 140 / 165 mm) with rows at compass bearing 147 degrees, in a
mine grid near (512000, 7012000), the way Kirra, Surpac and Surface Manager write such a pattern.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import ezdxf

from dp3_cp.io.fence import boundary_str
from dp3_cp.io.holes import Hole
from dp3_cp.io.iredes import write_iredes
from dp3_cp.io.synthetic import FIXED_DATE, pattern_holes, write_pattern_iredes

HERE = Path(__file__).resolve().parent
REAL = HERE.parent.parent.parent / "instances" / "real"
E0, N0, Z0 = 512000.123456789, 7012000.987654321, 1245.0


def small_pattern() -> list[Hole]:
    holes = pattern_holes(24, spacing=3.6, burden=3.0, bearing=147.0, origin=(E0, N0), elevation=Z0,
                          diameters=(140.0, 165.0), seed=3, prefix="P")
    out = []
    for k, h in enumerate(holes):  # the last row inclined 15 degrees from vertical, towards bearing 237
        dip, brg = (75.0, 237.0) if k >= 16 else (90.0, None)
        out.append(Hole(h.id, h.x, h.y, h.z, h.depth, "", h.diameter_mm, "Production",
                        "Drilled" if k in (3, 11) else "Undrilled", dip, brg))
    return out


def rig_fleet(holes: list[Hole], model: str, n: int, bearing: float = 147.0, gap: float = 10.0) -> dict:
    """``n`` rigs lined up before the first row, heading along the rows."""
    brg = math.radians(bearing)
    along, across = (math.sin(brg), math.cos(brg)), (-math.cos(brg), math.sin(brg))
    first = holes[0]
    heading = (90.0 - bearing) % 360.0
    rigs = []
    for k in range(n):
        x = first.x - across[0] * gap + along[0] * 16.0 * k
        y = first.y - across[1] * gap + along[1] * 16.0 * k
        pose = {"x": round(x, 3), "y": round(y, 3), "heading_deg": heading}
        rigs.append({"id": f"R{k + 1}", "model": model, "start": pose, "park": dict(pose)})
    return {"rigs": rigs}


def main() -> None:
    holes = small_pattern()
    write_iredes(holes, HERE / "real_sm.xml", overwrite=True, plan_id="P12_B3", comment="pattern 12, bench 3",
                 created=FIXED_DATE)
    toe = [h.toe() for h in holes]
    rows = {
        4: lambda h, t: [h.id, h.x, h.y, h.z],
        7: lambda h, t: [h.id, h.x, h.y, h.z, *t],
        9: lambda h, t: [h.id, h.x, h.y, h.z, *t, h.diameter_mm, h.type],
        12: lambda h, t: [h.id, h.x, h.y, h.z, *t, h.diameter_mm, h.type, f"P12:::{h.id}", 0, "#FF0000"],
        14: lambda h, t: ["P12", "hole", h.id, h.x, h.y, h.z, *t, h.diameter_mm, h.type, f"P12:::{h.id}", 0,
                          "#FF0000"],
    }
    for n, row in rows.items():
        lines = [",".join(str(v) for v in row(h, t)) for h, t in zip(holes, toe)]
        (HERE / f"real_kirra_{n}col.csv").write_text("\n".join(lines) + "\n")
    head = "Hole Name,Collar X,Collar Y,Collar Z,Toe X,Toe Y,Toe Z,Drill Length,Diameter,Hole Type,Status"
    lines = [head] + [",".join(str(v) for v in (h.id, h.x, h.y, h.z, *t, h.depth, h.diameter_mm, h.type, h.status))
                      for h, t in zip(holes, toe)]
    (HERE / "real_kirra_headed.csv").write_text("\n".join(lines) + "\n")
    head = "BHID;EAST;NORTH;RL;DEPTH;DIP;AZIMUTH;HOLE_DIA"
    lines = [head] + [";".join(str(v) for v in (h.id, h.x, h.y, h.z, h.depth, -(h.dip_deg or 90.0),
                                                 h.bearing_deg or 0.0, h.diameter_mm)) for h in holes]
    (HERE / "real_surpac.csv").write_text("\n".join(lines) + "\n")
    (HERE / "real_fleet.json").write_text(json.dumps(rig_fleet(holes, "smartroc-d65", 2), indent=1) + "\n")
    # boundaries around the pattern (crest) with a cable box inside, as DXF and Surpac string
    xs, ys = [h.x for h in holes], [h.y for h in holes]
    fence = [(min(xs) - 40, min(ys) - 40), (max(xs) + 40, min(ys) - 40), (max(xs) + 40, max(ys) + 40),
             (min(xs) - 40, max(ys) + 40)]
    box = [(max(xs) + 20, min(ys) - 30), (max(xs) + 26, min(ys) - 30), (max(xs) + 26, min(ys) - 24),
           (max(xs) + 20, min(ys) - 24)]
    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_lwpolyline(fence, close=True, dxfattribs={"layer": "CREST"})
    msp.add_lwpolyline(box, close=True, dxfattribs={"layer": "HAZARD"})
    msp.add_lwpolyline(fence[:2], dxfattribs={"layer": "TOE"})  # an open line: skipped
    doc.saveas(HERE / "real_boundary.dxf")
    (HERE / "real_boundary.str").write_text(boundary_str([fence, box], name="p12_b3_crest"))
    small = [(min(xs) + 5, min(ys) + 5), (max(xs) - 5, min(ys) + 5), (max(xs) - 5, max(ys) - 5),
             (min(xs) + 5, max(ys) - 5)]
    (HERE / "real_boundary_small.str").write_text(boundary_str([small], name="too_small"))
    # 600 holes for the lead's scale tests, and the fleet of three SmartROC D65 beside them
    big = write_pattern_iredes(REAL / "p600.xml", 600, overwrite=True, spacing=6.0, burden=5.2, bearing=147.0,
                               diameters=(140.0, 165.0), drilled=4, seed=0)
    from dp3_cp.io import read_iredes
    (REAL / "fleet_d65.json").write_text(json.dumps(rig_fleet(read_iredes(big), "smartroc-d65", 3, gap=18.0),
                                                    indent=1) + "\n")


if __name__ == "__main__":
    main()
