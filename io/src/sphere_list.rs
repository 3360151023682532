//! Sphere lists (a DEM pack's grains): CSV `x_mm,y_mm,z_mm,r_mm,material` with a header, and a
//! legacy-VTK point file (POLYDATA with `radius_mm` and `material` point data) for ParaView's
//! glyph filter. Lengths in mm, as a user reads them.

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

pub fn write_csv(path: &Path, rows: &[SphereRow]) -> Result<()> {
    atomic::write_file(path, |w| {
        let io = |e| Error::io(path, e);
        writeln!(w, "{HEADER}").map_err(io)?;
        for r in rows {
            writeln!(w, "{},{},{},{},{}", r.centre_mm[0], r.centre_mm[1], r.centre_mm[2], r.radius_mm, r.material).map_err(io)?;
        }
        Ok(())
    })
}

/// Read a sphere CSV written by [`write_csv`] (or by hand: the header names the columns; a
/// missing `material` column reads as "grain").
pub fn read_csv(path: &Path) -> Result<Vec<SphereRow>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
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
    Ok(out)
}

/// Legacy VTK POLYDATA of the centres, with radius and material index as point data.
pub fn write_vtk(path: &Path, rows: &[SphereRow], title: &str) -> Result<()> {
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
        write_csv(&p, &rows).unwrap();
        assert_eq!(read_csv(&p).unwrap(), rows);
        write_vtk(&dir.path().join("s.vtk"), &rows, "pack").unwrap();
        let v = std::fs::read_to_string(dir.path().join("s.vtk")).unwrap();
        assert!(v.contains("POINTS 2 double") && v.contains("SCALARS material int 1"));
        std::fs::write(&p, "x_mm,y_mm,z_mm,r_mm\n1,2,3,-1\n").unwrap();
        let e = read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("positive"), "{e}");
        std::fs::write(&p, "x,y,z,r\n").unwrap();
        assert!(read_csv(&p).unwrap_err().to_string().contains("mm"));
    }
}
