//! Fields on triangle meshes as HDF5 + XDMF, which ParaView (and VisIt, meshio, h5py) open:
//!
//! ```text
//! <stem>.h5    /mesh/geometry (N x 2 f64), /mesh/topology (M x k i64: 3 or 6 nodes),
//!              /fields/<name> (N x 3 f64 vectors, z = 0; or N scalars), and attributes on the
//!              root group: reals (f64), integers (i64: m, dofs, ...) and text (potential, ...)
//! <stem>.xdmf  XDMF 3 description pointing into <stem>.h5
//! ```
//! Written from one process (the drivers gather to rank 0 first).

use super::{write_text, OutputError};
use std::path::{Path, PathBuf};

/// A nodal field: 2-D vectors (e.g. a displacement or an eigenvector) or scalars.
pub enum NodalField<'a> {
    Vector(&'a [[f64; 2]]),
    Scalar(&'a [f64]),
}

/// An attribute of the file: a real, an integer or a text.
#[derive(Debug, Clone, PartialEq)]
pub enum Attr {
    Real(f64),
    Int(i64),
    Text(String),
}

/// A triangle mesh and its nodal fields.
pub struct FieldFile<'a> {
    pub nodes: &'a [[f64; 2]],
    /// Triangles (3 nodes) or quadratic triangles (6 nodes: vertices, then mid-edges 01, 12, 20).
    pub cells: &'a [Vec<usize>],
    pub fields: Vec<(&'a str, NodalField<'a>)>,
    /// Attributes stored on the root group (alpha, m, potential, ...).
    pub attributes: Vec<(&'a str, Attr)>,
}

fn h5err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Io {
        path: path.into(),
        source: std::io::Error::other(e.to_string()),
    }
}

impl FieldFile<'_> {
    /// Writes `<stem>.h5` and `<stem>.xdmf`; returns both paths.
    pub fn write(&self, stem: &Path) -> Result<Vec<PathBuf>, OutputError> {
        let h5 = stem.with_extension("h5");
        let xdmf = stem.with_extension("xdmf");
        let n = self.nodes.len();
        let k = self.cells.first().map(|c| c.len()).unwrap_or(3);
        if self
            .cells
            .iter()
            .any(|c| c.len() != k || c.iter().any(|&v| v >= n))
        {
            return Err(h5err(
                &h5,
                "cells must all have the same node count and index existing nodes",
            ));
        }
        let file = hdf5::File::create(&h5).map_err(|e| h5err(&h5, e))?;
        let geometry: Vec<f64> = self.nodes.iter().flat_map(|p| [p[0], p[1]]).collect();
        let topology: Vec<i64> = self
            .cells
            .iter()
            .flat_map(|c| c.iter().map(|&v| v as i64))
            .collect();
        let mesh = file.create_group("mesh").map_err(|e| h5err(&h5, e))?;
        mesh.new_dataset::<f64>()
            .shape([n, 2])
            .create("geometry")
            .and_then(|d| d.write_raw(&geometry))
            .map_err(|e| h5err(&h5, e))?;
        mesh.new_dataset::<i64>()
            .shape([self.cells.len(), k])
            .create("topology")
            .and_then(|d| d.write_raw(&topology))
            .map_err(|e| h5err(&h5, e))?;
        let fields = file.create_group("fields").map_err(|e| h5err(&h5, e))?;
        let file_name = h5
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut attrs_xml = String::new();
        for (name, field) in &self.fields {
            match field {
                NodalField::Vector(v) => {
                    if v.len() != n {
                        return Err(h5err(
                            &h5,
                            format!("field {name} has {} values for {n} nodes", v.len()),
                        ));
                    }
                    let data: Vec<f64> = v.iter().flat_map(|x| [x[0], x[1], 0.0]).collect();
                    fields
                        .new_dataset::<f64>()
                        .shape([n, 3])
                        .create(*name)
                        .and_then(|d| d.write_raw(&data))
                        .map_err(|e| h5err(&h5, e))?;
                    attrs_xml += &format!(
                        "      <Attribute Name=\"{name}\" AttributeType=\"Vector\" Center=\"Node\">\n        <DataItem Dimensions=\"{n} 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{file_name}:/fields/{name}</DataItem>\n      </Attribute>\n"
                    );
                }
                NodalField::Scalar(v) => {
                    if v.len() != n {
                        return Err(h5err(
                            &h5,
                            format!("field {name} has {} values for {n} nodes", v.len()),
                        ));
                    }
                    fields
                        .new_dataset::<f64>()
                        .shape([n])
                        .create(*name)
                        .and_then(|d| d.write_raw(v))
                        .map_err(|e| h5err(&h5, e))?;
                    attrs_xml += &format!(
                        "      <Attribute Name=\"{name}\" AttributeType=\"Scalar\" Center=\"Node\">\n        <DataItem Dimensions=\"{n}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{file_name}:/fields/{name}</DataItem>\n      </Attribute>\n"
                    );
                }
            }
        }
        for (name, value) in &self.attributes {
            match value {
                Attr::Real(v) => file
                    .new_attr::<f64>()
                    .create(*name)
                    .and_then(|a| a.write_scalar(v)),
                Attr::Int(v) => file
                    .new_attr::<i64>()
                    .create(*name)
                    .and_then(|a| a.write_scalar(v)),
                Attr::Text(t) => {
                    let t: hdf5::types::VarLenUnicode = t
                        .parse()
                        .map_err(|e| h5err(&h5, format!("attribute {name}: {e}")))?;
                    file.new_attr::<hdf5::types::VarLenUnicode>()
                        .create(*name)
                        .and_then(|a| a.write_scalar(&t))
                }
            }
            .map_err(|e| h5err(&h5, e))?;
        }
        drop(file);
        let topo = if k == 6 { "Triangle_6" } else { "Triangle" };
        let xml = format!(
            "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n  <Domain>\n    <Grid Name=\"restube\" GridType=\"Uniform\">\n      <Topology TopologyType=\"{topo}\" NumberOfElements=\"{m}\">\n        <DataItem Dimensions=\"{m} {k}\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">{file_name}:/mesh/topology</DataItem>\n      </Topology>\n      <Geometry GeometryType=\"XY\">\n        <DataItem Dimensions=\"{n} 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{file_name}:/mesh/geometry</DataItem>\n      </Geometry>\n{attrs_xml}    </Grid>\n  </Domain>\n</Xdmf>\n",
            m = self.cells.len()
        );
        write_text(&xdmf, &xml)?;
        Ok(vec![h5, xdmf])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_mesh_and_fields_that_read_back() {
        let dir = std::env::temp_dir().join(format!("restube-fields-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let nodes = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        let cells = vec![vec![0, 1, 2], vec![1, 3, 2]];
        let u = [[0.1, 0.0], [0.2, 0.1], [0.0, -0.3], [0.5, 0.5]];
        let p = [1.0, 2.0, 3.0, 4.0];
        let f = FieldFile {
            nodes: &nodes,
            cells: &cells,
            fields: vec![("u", NodalField::Vector(&u)), ("p", NodalField::Scalar(&p))],
            attributes: vec![
                ("alpha", Attr::Real(2.5)),
                ("m", Attr::Int(8)),
                ("potential", Attr::Text("parabolic".into())),
            ],
        };
        let files = f.write(&dir.join("t")).unwrap();
        let h = hdf5::File::open(&files[0]).unwrap();
        let g: Vec<f64> = h.dataset("mesh/geometry").unwrap().read_raw().unwrap();
        assert_eq!(g, vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let t: Vec<i64> = h.dataset("mesh/topology").unwrap().read_raw().unwrap();
        assert_eq!(t, vec![0, 1, 2, 1, 3, 2]);
        let uu: Vec<f64> = h.dataset("fields/u").unwrap().read_raw().unwrap();
        assert_eq!(uu[3..6], [0.2, 0.1, 0.0]);
        let a: f64 = h.attr("alpha").unwrap().read_scalar().unwrap();
        assert_eq!(a, 2.5);
        let m = h.attr("m").unwrap();
        assert_eq!(
            m.dtype().unwrap().to_descriptor().unwrap(),
            hdf5::types::TypeDescriptor::Integer(hdf5::types::IntSize::U8)
        );
        assert_eq!(m.read_scalar::<i64>().unwrap(), 8);
        let t: hdf5::types::VarLenUnicode = h.attr("potential").unwrap().read_scalar().unwrap();
        assert_eq!(t.as_str(), "parabolic");
        let x = std::fs::read_to_string(&files[1]).unwrap();
        assert!(
            x.contains("TopologyType=\"Triangle\"")
                && x.contains("t.h5:/fields/u")
                && x.contains("Dimensions=\"4 3\"")
        );
        // Bad input is an error, not a corrupt file.
        let bad = FieldFile {
            nodes: &nodes,
            cells: &[vec![0, 1, 9]],
            fields: vec![],
            attributes: vec![],
        };
        assert!(bad.write(&dir.join("bad")).is_err());
    }
}
