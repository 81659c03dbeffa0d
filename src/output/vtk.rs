//! ParaView output: each frame as a `.vtu` (unstructured grid of vertices, raw binary appended
//! data, little endian, UInt64 headers) with the fields of the `.npy` frames, and a `.pvd` time
//! series. Written atomically like every other output.

use std::fmt::Write as _;
use std::path::Path;

/// One point-data array of a frame.
pub enum Field<'a> {
    F32 {
        name: &'a str,
        components: usize,
        data: &'a [f32],
    },
    U8 {
        name: &'a str,
        data: &'a [u8],
    },
}

fn push_block(blob: &mut Vec<u8>, bytes: &[u8]) -> usize {
    let offset = blob.len();
    blob.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    blob.extend_from_slice(bytes);
    offset
}

/// The bytes of a `.vtu` file: `points` (N × 3, m) as VTK vertices with `fields` as point data.
pub fn vtu_bytes(points: &[[f32; 3]], fields: &[Field]) -> Vec<u8> {
    let n = points.len();
    let mut blob = Vec::new();
    let mut xml = String::new();
    let pts: Vec<u8> = points
        .iter()
        .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()))
        .collect();
    let o_pts = push_block(&mut blob, &pts);
    let conn: Vec<u8> = (0..n as i64).flat_map(|i| i.to_le_bytes()).collect();
    let o_conn = push_block(&mut blob, &conn);
    let offs: Vec<u8> = (1..=n as i64).flat_map(|i| i.to_le_bytes()).collect();
    let o_offs = push_block(&mut blob, &offs);
    let o_types = push_block(&mut blob, &vec![1u8; n]); // VTK_VERTEX
    let _ = writeln!(xml, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(
        xml,
        r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
    );
    let _ = writeln!(
        xml,
        "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">"
    );
    let _ = writeln!(
        xml,
        r#"      <Points><DataArray type="Float32" NumberOfComponents="3" format="appended" offset="{o_pts}"/></Points>"#
    );
    let _ = writeln!(xml, "      <Cells>");
    let _ = writeln!(
        xml,
        r#"        <DataArray type="Int64" Name="connectivity" format="appended" offset="{o_conn}"/>"#
    );
    let _ = writeln!(
        xml,
        r#"        <DataArray type="Int64" Name="offsets" format="appended" offset="{o_offs}"/>"#
    );
    let _ = writeln!(
        xml,
        r#"        <DataArray type="UInt8" Name="types" format="appended" offset="{o_types}"/>"#
    );
    let _ = writeln!(xml, "      </Cells>\n      <PointData>");
    for f in fields {
        match f {
            Field::F32 {
                name,
                components,
                data,
            } => {
                let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
                let o = push_block(&mut blob, &bytes);
                let _ = writeln!(
                    xml,
                    r#"        <DataArray type="Float32" Name="{name}" NumberOfComponents="{components}" format="appended" offset="{o}"/>"#
                );
            }
            Field::U8 { name, data } => {
                let o = push_block(&mut blob, data);
                let _ = writeln!(
                    xml,
                    r#"        <DataArray type="UInt8" Name="{name}" NumberOfComponents="1" format="appended" offset="{o}"/>"#
                );
            }
        }
    }
    let _ = writeln!(
        xml,
        "      </PointData>\n    </Piece>\n  </UnstructuredGrid>"
    );
    let _ = write!(xml, "  <AppendedData encoding=\"raw\">\n   _");
    let mut out = xml.into_bytes();
    out.extend_from_slice(&blob);
    out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    out
}

/// The `.pvd` collection of (time [s], file relative to the .pvd) pairs.
pub fn pvd_bytes(entries: &[(f64, String)]) -> Vec<u8> {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (t, f) in entries {
        let _ = writeln!(
            s,
            r#"    <DataSet timestep="{t}" group="" part="0" file="{f}"/>"#
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s.into_bytes()
}

pub fn write_vtu(path: &Path, points: &[[f32; 3]], fields: &[Field]) -> std::io::Result<()> {
    super::write_atomic(path, &vtu_bytes(points, fields))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parse the appended block at `offset` (after the `_` marker): UInt64 length, then bytes.
    fn block(file: &[u8], offset: usize) -> &[u8] {
        let start = file.windows(5).position(|w| w == b"\n   _").unwrap() + 5;
        let at = start + offset;
        let len = u64::from_le_bytes(file[at..at + 8].try_into().unwrap()) as usize;
        &file[at + 8..at + 8 + len]
    }

    fn offset_of(xml: &str, name: &str) -> usize {
        let i = xml.find(name).unwrap();
        let j = xml[i..].find("offset=\"").unwrap() + i + 8;
        xml[j..].split('"').next().unwrap().parse().unwrap()
    }

    #[test]
    fn vtu_round_trips_points_and_fields() {
        let pts = [[0.0f32, 1.0, 2.0], [3.0, 4.0, 5.0], [-1.5, 0.25, 1e6]];
        let p = [10.0f32, -20.0, 30.5];
        let phase = [0u8, 1, 3];
        let file = vtu_bytes(
            &pts,
            &[
                Field::F32 {
                    name: "p",
                    components: 1,
                    data: &p,
                },
                Field::U8 {
                    name: "phase",
                    data: &phase,
                },
            ],
        );
        let xml_end = file.windows(5).position(|w| w == b"\n   _").unwrap();
        let xml = std::str::from_utf8(&file[..xml_end]).unwrap();
        assert!(xml.contains(r#"NumberOfPoints="3""#) && xml.contains(r#"header_type="UInt64""#));
        let points: Vec<f32> = block(&file, offset_of(xml, "<Points>"))
            .chunks(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(points, pts.iter().flatten().copied().collect::<Vec<_>>());
        let pv: Vec<f32> = block(&file, offset_of(xml, r#"Name="p""#))
            .chunks(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(pv, p);
        assert_eq!(block(&file, offset_of(xml, r#"Name="phase""#)), phase);
        assert_eq!(block(&file, offset_of(xml, r#"Name="types""#)), [1u8, 1, 1]);
        let offs: Vec<i64> = block(&file, offset_of(xml, r#"Name="offsets""#))
            .chunks(8)
            .map(|b| i64::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(offs, [1, 2, 3]);
        assert!(file.ends_with(b"</VTKFile>\n"));
    }

    #[test]
    fn pvd_lists_the_frames() {
        let s = String::from_utf8(pvd_bytes(&[
            (0.0, "vtk/000000.vtu".into()),
            (0.5, "vtk/000001.vtu".into()),
        ]))
        .unwrap();
        assert!(
            s.contains(r#"timestep="0.5""#)
                && s.contains("vtk/000001.vtu")
                && s.contains(r#"type="Collection""#)
        );
    }
}
