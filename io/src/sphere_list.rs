//! Sphere lists (a DEM pack's grains): CSV `x_mm,y_mm,z_mm,r_mm,material` with a header, and a
//! legacy-VTK point file (POLYDATA with `radius_mm` and `material` point data, and optionally a
//! tensor per sphere) for ParaView's glyph filter. Lengths in mm, as a user reads them.

use crate::atomic;
use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// One sphere: centre and radius in mm, material name.
#[derive(Clone, Debug, PartialEq)]
pub struct SphereRow {
    pub centre_mm: [f64; 3],
    pub radius_mm: f64,
    pub material: String,
}

const HEADER: &str = "x_mm,y_mm,z_mm,r_mm,material";

/// The box the spheres live in: from the origin to `size_mm` (for a fracture pack, the walls at
/// z = 0 and z = height), and which axes wrap. Kept in a `# box_mm X Y Z periodic 1 1 0` line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereBox {
    pub size_mm: [f64; 3],
    pub periodic: [bool; 3],
}

pub fn write_csv(path: &Path, rows: &[SphereRow], bx: Option<&SphereBox>) -> Result<()> {
    atomic::write_file(path, |w| {
        let io = |e| Error::io(path, e);
        if let Some(b) = bx {
            let p = b.periodic.map(|v| v as u8);
            writeln!(w, "# box_mm {} {} {} periodic {} {} {}", b.size_mm[0], b.size_mm[1], b.size_mm[2], p[0], p[1], p[2]).map_err(io)?;
        }
        writeln!(w, "{HEADER}").map_err(io)?;
        for r in rows {
            writeln!(w, "{},{},{},{},{}", r.centre_mm[0], r.centre_mm[1], r.centre_mm[2], r.radius_mm, r.material).map_err(io)?;
        }
        Ok(())
    })
}

/// Read a sphere CSV written by [`write_csv`] (or by hand: the header names the columns; a
/// missing `material` column reads as "grain"), with its box line if it has one.
pub fn read_csv(path: &Path) -> Result<(Vec<SphereRow>, Option<SphereBox>)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut bx = None;
    if let Some(l) = text.lines().find(|l| l.starts_with("# box_mm")) {
        let f: Vec<&str> = l.split_whitespace().collect();
        let num = |k: usize| f.get(k).and_then(|s| s.parse::<f64>().ok());
        match (num(2), num(3), num(4), num(6), num(7), num(8)) {
            (Some(x), Some(y), Some(z), Some(a), Some(b), Some(c)) if x > 0.0 && y > 0.0 && z > 0.0 => {
                bx = Some(SphereBox { size_mm: [x, y, z], periodic: [a != 0.0, b != 0.0, c != 0.0] })
            }
            _ => return Err(Error::new(path, format!("box line '{l}' must read '# box_mm X Y Z periodic 0|1 0|1 0|1'"))),
        }
    }
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (_, header) = lines.next().ok_or_else(|| Error::new(path, "is empty: expected a header x_mm,y_mm,z_mm,r_mm[,material]"))?;
    let cols: Vec<&str> = header.split(',').map(|c| c.trim()).collect();
    let find = |name: &str| cols.iter().position(|c| *c == name);
    let (x, y, z, r) = match (find("x_mm"), find("y_mm"), find("z_mm"), find("r_mm")) {
        (Some(x), Some(y), Some(z), Some(r)) => (x, y, z, r),
        _ => return Err(Error::new(path, format!("header '{header}' lacks x_mm, y_mm, z_mm or r_mm (lengths in mm)"))),
    };
    let m = find("material");
    let mut out = Vec::new();
    for (n, line) in lines {
        let f: Vec<&str> = line.split(',').map(|c| c.trim()).collect();
        let num = |k: usize| -> Result<f64> {
            f.get(k).and_then(|s| s.parse::<f64>().ok()).filter(|v| v.is_finite()).ok_or_else(|| Error::new(path, format!("line {}: column {} is not a number: '{line}'", n + 1, k + 1)))
        };
        let row = SphereRow { centre_mm: [num(x)?, num(y)?, num(z)?], radius_mm: num(r)?, material: m.and_then(|k| f.get(k)).unwrap_or(&"grain").to_string() };
        if row.radius_mm <= 0.0 {
            return Err(Error::new(path, format!("line {}: radius {} mm must be positive", n + 1, row.radius_mm)));
        }
        out.push(row);
    }
    Ok((out, bx))
}

/// Legacy VTK POLYDATA of the centres, with radius and material index as point data, and
/// optionally one 3 × 3 tensor per sphere (`(name, tensors)`, row-major, in the caller's units),
/// e.g. each grain's stress, for ParaView's tensor glyphs.
pub fn write_vtk(path: &Path, rows: &[SphereRow], title: &str, tensors: Option<(&str, &[[[f64; 3]; 3]])>) -> Result<()> {
    if let Some((name, t)) = tensors {
        if t.len() != rows.len() {
            return Err(Error::new(path, format!("{} tensors '{name}' for {} spheres", t.len(), rows.len())));
        }
        if name.is_empty() || name.contains(char::is_whitespace) {
            return Err(Error::new(path, format!("VTK array name '{name}' must be one word")));
        }
    }
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.material.as_str()) {
            names.push(&r.material);
        }
    }
    atomic::write_file(path, |w| {
        let io = |e| Error::io(path, e);
        let t: String = title.chars().filter(|c| *c != '\n').take(200).collect();
        writeln!(w, "# vtk DataFile Version 3.0\n{t}\nASCII\nDATASET POLYDATA\nPOINTS {} double", rows.len()).map_err(io)?;
        for r in rows {
            writeln!(w, "{} {} {}", r.centre_mm[0], r.centre_mm[1], r.centre_mm[2]).map_err(io)?;
        }
        writeln!(w, "VERTICES {} {}", rows.len(), 2 * rows.len()).map_err(io)?;
        for k in 0..rows.len() {
            writeln!(w, "1 {k}").map_err(io)?;
        }
        writeln!(w, "POINT_DATA {}\nSCALARS radius_mm double 1\nLOOKUP_TABLE default", rows.len()).map_err(io)?;
        for r in rows {
            writeln!(w, "{}", r.radius_mm).map_err(io)?;
        }
        writeln!(w, "SCALARS material int 1\nLOOKUP_TABLE default").map_err(io)?;
        for r in rows {
            writeln!(w, "{}", names.iter().position(|n| *n == r.material).unwrap_or(0)).map_err(io)?;
        }
        if let Some((name, ts)) = tensors {
            writeln!(w, "TENSORS {name} double").map_err(io)?;
            for t in ts {
                for row in t {
                    writeln!(w, "{} {} {}", row[0], row[1], row[2]).map_err(io)?;
                }
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn csv_round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.csv");
        let rows = vec![
            SphereRow { centre_mm: [0.1, 0.2, 0.3], radius_mm: 0.315, material: "ceramic".into() },
            SphereRow { centre_mm: [1.0, 2.0, 3.0], radius_mm: 0.2125, material: "sand".into() },
        ];
        let bx = SphereBox { size_mm: [5.0, 5.0, 2.5], periodic: [true, true, false] };
        write_csv(&p, &rows, Some(&bx)).unwrap();
        assert_eq!(read_csv(&p).unwrap(), (rows.clone(), Some(bx)));
        let t = [[[1.0, 0.5, 0.0], [0.5, 2.0, 0.0], [0.0, 0.0, 3.0]], [[0.0; 3]; 3]];
        write_vtk(&dir.path().join("s.vtk"), &rows, "pack", Some(("stress_psi", &t))).unwrap();
        let v = std::fs::read_to_string(dir.path().join("s.vtk")).unwrap();
        assert!(v.contains("POINTS 2 double") && v.contains("SCALARS material int 1"));
        // Three rows per tensor after the TENSORS line, in sphere order.
        let after: Vec<&str> = v.lines().skip_while(|l| *l != "TENSORS stress_psi double").skip(1).collect();
        assert_eq!(after, ["1 0.5 0", "0.5 2 0", "0 0 3", "0 0 0", "0 0 0", "0 0 0"]);
        assert!(write_vtk(&dir.path().join("t.vtk"), &rows, "pack", Some(("stress_psi", &t[..1]))).is_err());
        std::fs::write(&p, "x_mm,y_mm,z_mm,r_mm\n1,2,3,-1\n").unwrap();
        let e = read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("positive"), "{e}");
        std::fs::write(&p, "x,y,z,r\n").unwrap();
        assert!(read_csv(&p).unwrap_err().to_string().contains("mm"));
    }
}
