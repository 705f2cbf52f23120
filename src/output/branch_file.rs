//! One continuation run on disk, for post-processing and for `--resume`:
//!
//! ```text
//! <stem>.h5     /mesh/geometry (N x 2), /mesh/topology (M x 3, or M x 6 for P2 fields)
//!               /steps/<column>            one value per completed step (f64, or i64 for counts)
//!               /steps/spectrum            steps x (m_max + 1): the free face's |c_m|
//!               /fields/<step>/displacement (N x 3), /fields/<step>/pressure (N)
//!               /fields/<step>/<raw>       the solver's own vectors (state, tangent) for --resume
//!               /events/<column>           one value per located event (fold, bifurcation, ...)
//!               attributes on /: the run's description; completed_steps; stop (once stopped)
//! <stem>.xdmf   a Temporal collection (Time = step number), one grid per step with the
//!               displacement, the pressure and alpha (full precision), which ParaView opens
//! <stem>.csv    the per-step columns
//! ```
//! The writer takes plain data and knows no solver. The HDF5 file is opened, extended, and closed
//! again for each step, so between steps it is complete and closed: a run killed at any moment
//! leaves every completed step readable (only a kill inside the few milliseconds of a write can
//! lose that step). `completed_steps` is written last; [`BranchFile::open`] trusts nothing beyond
//! it and cuts the columns back to it. The XDMF and CSV files are rewritten whole (to a temporary
//! file, then renamed) after each step.

use super::{write_text, OutputError};
use hdf5::types::VarLenUnicode;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// An attribute of the run (its description).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
    Text(String),
}

/// A per-step (or per-event) column: reals, or integers (counts, wavenumbers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    pub name: &'static str,
    pub integer: bool,
}

impl Column {
    pub const fn real(name: &'static str) -> Self {
        Column {
            name,
            integer: false,
        }
    }
    pub const fn integer(name: &'static str) -> Self {
        Column {
            name,
            integer: true,
        }
    }
}

/// The output mesh: nodes and 3- or 6-node triangles.
pub struct RunMesh<'a> {
    pub nodes: &'a [[f64; 2]],
    pub cells: &'a [Vec<usize>],
}

/// The fields of one step on the output mesh, and raw vectors to store beside them.
pub struct StepFields<'a> {
    pub displacement: &'a [[f64; 2]],
    pub pressure: &'a [f64],
    pub raw: Vec<(&'static str, &'a [f64])>,
}

/// The file's layout: which columns, how long a spectrum.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub steps: Vec<Column>,
    pub events: Vec<Column>,
    pub spectrum: usize,
}

/// What a run file holds, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Stored {
    pub attributes: Vec<(String, Value)>,
    /// One row per completed step, in the layout's column order.
    pub steps: Vec<Vec<f64>>,
    pub spectra: Vec<Vec<f64>>,
    pub events: Vec<Vec<f64>>,
}

/// A run file being written.
pub struct BranchFile {
    h5: PathBuf,
    xdmf: PathBuf,
    csv: PathBuf,
    layout: Layout,
    nodes: usize,
    cells: usize,
    nodes_per_cell: usize,
    rows: Vec<Vec<f64>>,
    events: usize,
}

fn h5err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Io {
        path: path.into(),
        source: std::io::Error::other(e.to_string()),
    }
}

/// `path` with `suffix` appended (`run` -> `run.h5`), keeping dots in the stem.
fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Writes `text` to a temporary file beside `path`, then renames it: readers see the old or the
/// new file, never half of one.
fn replace_text(path: &Path, text: &str) -> Result<(), OutputError> {
    let tmp = with_suffix(path, ".tmp");
    write_text(&tmp, text)?;
    std::fs::rename(&tmp, path).map_err(|source| OutputError::Io {
        path: path.into(),
        source,
    })
}

fn field_group(step: usize) -> String {
    format!("fields/{step:06}")
}

impl BranchFile {
    /// The files `<stem>.h5`, `.xdmf`, `.csv`.
    pub fn paths(stem: &Path) -> [PathBuf; 3] {
        [
            with_suffix(stem, ".h5"),
            with_suffix(stem, ".xdmf"),
            with_suffix(stem, ".csv"),
        ]
    }

    /// Creates the run file (replacing one that exists) with the mesh, the attributes and empty
    /// columns.
    pub fn create(
        stem: &Path,
        mesh: &RunMesh,
        attributes: &[(&str, Value)],
        layout: Layout,
    ) -> Result<Self, OutputError> {
        let [h5, xdmf, csv] = Self::paths(stem);
        let n = mesh.nodes.len();
        let k = mesh.cells.first().map_or(3, |c| c.len());
        if mesh
            .cells
            .iter()
            .any(|c| c.len() != k || c.iter().any(|&v| v >= n))
            || !(k == 3 || k == 6)
        {
            return Err(h5err(
                &h5,
                "cells must all have 3 (or all 6) nodes that exist",
            ));
        }
        let e = |e| h5err(&h5, e);
        let file = hdf5::File::create(&h5).map_err(e)?;
        let g = file.create_group("mesh").map_err(e)?;
        let geometry: Vec<f64> = mesh.nodes.iter().flat_map(|p| *p).collect();
        let topology: Vec<i64> = mesh
            .cells
            .iter()
            .flat_map(|c| c.iter().map(|&v| v as i64))
            .collect();
        g.new_dataset::<f64>()
            .shape([n, 2])
            .create("geometry")
            .and_then(|d| d.write_raw(&geometry))
            .map_err(e)?;
        g.new_dataset::<i64>()
            .shape([mesh.cells.len(), k])
            .create("topology")
            .and_then(|d| d.write_raw(&topology))
            .map_err(e)?;
        for (name, value) in attributes {
            write_attribute(&file, name, value).map_err(e)?;
        }
        let steps = file.create_group("steps").map_err(e)?;
        let events = file.create_group("events").map_err(e)?;
        for (group, columns) in [(&steps, &layout.steps), (&events, &layout.events)] {
            for c in columns {
                if c.integer {
                    group
                        .new_dataset::<i64>()
                        .chunk(64)
                        .shape(0..)
                        .create(c.name)
                        .map_err(e)?;
                } else {
                    group
                        .new_dataset::<f64>()
                        .chunk(64)
                        .shape(0..)
                        .create(c.name)
                        .map_err(e)?;
                }
            }
        }
        steps
            .new_dataset::<f64>()
            .chunk([16, layout.spectrum.max(1)])
            .shape((
                hdf5::Extent::resizable(0),
                hdf5::Extent::fixed(layout.spectrum.max(1)),
            ))
            .create("spectrum")
            .map_err(e)?;
        file.create_group("fields").map_err(e)?;
        write_attribute(&file, "completed_steps", &Value::Integer(0)).map_err(e)?;
        write_attribute(&file, "completed_events", &Value::Integer(0)).map_err(e)?;
        drop(file);
        let out = BranchFile {
            h5,
            xdmf,
            csv,
            layout,
            nodes: n,
            cells: mesh.cells.len(),
            nodes_per_cell: k,
            rows: Vec::new(),
            events: 0,
        };
        out.rewrite_side_files()?;
        Ok(out)
    }

    /// Opens an existing run file to continue it: its columns are cut back to the completed steps
    /// (and events), and everything it holds is returned.
    pub fn open(stem: &Path, layout: Layout) -> Result<(Self, Stored), OutputError> {
        let [h5, xdmf, csv] = Self::paths(stem);
        let e = |e| h5err(&h5, e);
        let file = hdf5::File::open_rw(&h5).map_err(e)?;
        let completed = read_integer(&file, "completed_steps").map_err(e)? as usize;
        let completed_events = read_integer(&file, "completed_events").map_err(e)? as usize;
        let topo = file.dataset("mesh/topology").map_err(e)?;
        let shape = topo.shape();
        let nodes = file.dataset("mesh/geometry").map_err(e)?.shape()[0];
        let mut attributes = Vec::new();
        for name in file.attr_names().map_err(e)? {
            attributes.push((name.clone(), read_attribute(&file, &name).map_err(e)?));
        }
        let read_columns =
            |group: &str, columns: &[Column], count: usize| -> Result<Vec<Vec<f64>>, OutputError> {
                let mut cols = Vec::new();
                for c in columns {
                    let d = file.dataset(&format!("{group}/{}", c.name)).map_err(e)?;
                    if d.shape()[0] < count {
                        return Err(h5err(
                            &h5,
                            format!(
                                "{group}/{} has {} values for {count} completed",
                                c.name,
                                d.shape()[0]
                            ),
                        ));
                    }
                    d.resize(count).map_err(e)?;
                    let v: Vec<f64> = if c.integer {
                        d.read_raw::<i64>()
                            .map_err(e)?
                            .into_iter()
                            .map(|x| x as f64)
                            .collect()
                    } else {
                        d.read_raw::<f64>().map_err(e)?
                    };
                    cols.push(v);
                }
                Ok((0..count)
                    .map(|i| cols.iter().map(|c| c[i]).collect())
                    .collect())
            };
        let steps = read_columns("steps", &layout.steps, completed)?;
        let events = read_columns("events", &layout.events, completed_events)?;
        let spec = file.dataset("steps/spectrum").map_err(e)?;
        let width = spec.shape()[1];
        spec.resize([completed, width]).map_err(e)?;
        let flat: Vec<f64> = spec.read_raw().map_err(e)?;
        let spectra = flat.chunks(width.max(1)).map(|c| c.to_vec()).collect();
        // Fields of steps beyond the completed ones (a write that was cut short) go.
        let fields = file.group("fields").map_err(e)?;
        for name in fields.member_names().map_err(e)? {
            if name.parse::<usize>().map_or(true, |s| s >= completed) {
                fields.unlink(&name).map_err(e)?;
            }
        }
        drop(file);
        let out = BranchFile {
            h5,
            xdmf,
            csv,
            layout,
            nodes,
            cells: shape[0],
            nodes_per_cell: shape[1],
            rows: steps.clone(),
            events: completed_events,
        };
        out.rewrite_side_files()?;
        Ok((
            out,
            Stored {
                attributes,
                steps,
                spectra,
                events,
            },
        ))
    }

    pub fn h5_path(&self) -> &Path {
        &self.h5
    }
    pub fn xdmf_path(&self) -> &Path {
        &self.xdmf
    }
    pub fn csv_path(&self) -> &Path {
        &self.csv
    }

    /// The number of completed steps.
    pub fn steps(&self) -> usize {
        self.rows.len()
    }

    /// A raw vector stored with a completed step.
    pub fn read_raw(&self, step: usize, name: &str) -> Result<Vec<f64>, OutputError> {
        let e = |e| h5err(&self.h5, e);
        let file = hdf5::File::open(&self.h5).map_err(e)?;
        file.dataset(&format!("{}/{name}", field_group(step)))
            .and_then(|d| d.read_raw())
            .map_err(e)
    }

    /// The output mesh: nodes and cells (3 or 6 nodes each), as [`BranchFile::create`] wrote it.
    pub fn read_mesh(&self) -> Result<(Vec<[f64; 2]>, Vec<Vec<usize>>), OutputError> {
        let e = |e| h5err(&self.h5, e);
        let file = hdf5::File::open(&self.h5).map_err(e)?;
        let geometry: Vec<f64> = file
            .dataset("mesh/geometry")
            .and_then(|d| d.read_raw())
            .map_err(e)?;
        let topology = file.dataset("mesh/topology").map_err(e)?;
        let k = topology.shape().get(1).copied().unwrap_or(3).max(1);
        let cells: Vec<i64> = topology.read_raw().map_err(e)?;
        let nodes: Vec<[f64; 2]> = geometry.chunks_exact(2).map(|p| [p[0], p[1]]).collect();
        let cells: Vec<Vec<usize>> = cells
            .chunks_exact(k)
            .map(|c| c.iter().map(|&v| v as usize).collect())
            .collect();
        if cells.iter().flatten().any(|&v| v >= nodes.len()) {
            return Err(h5err(
                &self.h5,
                "the topology names nodes the geometry lacks",
            ));
        }
        Ok((nodes, cells))
    }

    /// The displacement (x, y) at each node of the output mesh at completed step `step`.
    pub fn read_displacement(&self, step: usize) -> Result<Vec<[f64; 2]>, OutputError> {
        if step >= self.rows.len() {
            return Err(h5err(
                &self.h5,
                format!("step {step} of {} completed", self.rows.len()),
            ));
        }
        let u = self.read_raw(step, "displacement")?;
        if u.len() != 3 * self.nodes {
            return Err(h5err(
                &self.h5,
                format!("{} displacement values for {} nodes", u.len(), self.nodes),
            ));
        }
        Ok(u.chunks_exact(3).map(|d| [d[0], d[1]]).collect())
    }

    /// Appends one completed step: its columns (in the layout's order), spectrum and fields.
    pub fn append(
        &mut self,
        row: &[f64],
        spectrum: &[f64],
        fields: &StepFields,
    ) -> Result<(), OutputError> {
        if row.len() != self.layout.steps.len() {
            return Err(h5err(
                &self.h5,
                format!(
                    "{} values for {} columns",
                    row.len(),
                    self.layout.steps.len()
                ),
            ));
        }
        if fields.displacement.len() != self.nodes || fields.pressure.len() != self.nodes {
            return Err(h5err(
                &self.h5,
                format!(
                    "fields of {} nodes for a mesh of {}",
                    fields.displacement.len(),
                    self.nodes
                ),
            ));
        }
        let step = self.rows.len();
        let e = |e| h5err(&self.h5, e);
        let file = hdf5::File::open_rw(&self.h5).map_err(e)?;
        let g = file.create_group(&field_group(step)).map_err(e)?;
        let u: Vec<f64> = fields
            .displacement
            .iter()
            .flat_map(|d| [d[0], d[1], 0.0])
            .collect();
        g.new_dataset::<f64>()
            .shape([self.nodes, 3])
            .create("displacement")
            .and_then(|d| d.write_raw(&u))
            .map_err(e)?;
        g.new_dataset::<f64>()
            .shape([self.nodes])
            .create("pressure")
            .and_then(|d| d.write_raw(fields.pressure))
            .map_err(e)?;
        for (name, v) in &fields.raw {
            g.new_dataset::<f64>()
                .shape([v.len()])
                .create(*name)
                .and_then(|d| d.write_raw(v))
                .map_err(e)?;
        }
        append_row(&file, "steps", &self.layout.steps, row, step).map_err(e)?;
        let spec = file.dataset("steps/spectrum").map_err(e)?;
        let width = spec.shape()[1];
        let mut padded = vec![0.0; width];
        padded.iter_mut().zip(spectrum).for_each(|(p, s)| *p = *s);
        spec.resize([step + 1, width]).map_err(e)?;
        spec.write_slice(&padded, (step, ..)).map_err(e)?;
        write_attribute(&file, "completed_steps", &Value::Integer(step as i64 + 1)).map_err(e)?;
        file.flush().map_err(e)?;
        drop(file);
        self.rows.push(row.to_vec());
        self.rewrite_side_files()
    }

    /// Appends one located event (its columns in the layout's order).
    pub fn add_event(&mut self, row: &[f64]) -> Result<(), OutputError> {
        let e = |e| h5err(&self.h5, e);
        let file = hdf5::File::open_rw(&self.h5).map_err(e)?;
        append_row(&file, "events", &self.layout.events, row, self.events).map_err(e)?;
        write_attribute(
            &file,
            "completed_events",
            &Value::Integer(self.events as i64 + 1),
        )
        .map_err(e)?;
        file.flush().map_err(e)?;
        self.events += 1;
        Ok(())
    }

    /// Sets (or replaces) an attribute of the run, e.g. the stop reason.
    pub fn set_attribute(&self, name: &str, value: &Value) -> Result<(), OutputError> {
        let e = |e| h5err(&self.h5, e);
        let file = hdf5::File::open_rw(&self.h5).map_err(e)?;
        write_attribute(&file, name, value).map_err(e)?;
        file.flush().map_err(e)
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.layout.steps.iter().position(|c| c.name == name)
    }

    fn rewrite_side_files(&self) -> Result<(), OutputError> {
        replace_text(&self.csv, &self.csv_text())?;
        replace_text(&self.xdmf, &self.xdmf_text())
    }

    fn csv_text(&self) -> String {
        let mut t = self
            .layout
            .steps
            .iter()
            .map(|c| c.name)
            .collect::<Vec<_>>()
            .join(",");
        t.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = row
                .iter()
                .zip(&self.layout.steps)
                .map(|(v, c)| {
                    if c.integer {
                        format!("{}", *v as i64)
                    } else {
                        format!("{v:e}")
                    }
                })
                .collect();
            t += &cells.join(",");
            t.push('\n');
        }
        t
    }

    fn xdmf_text(&self) -> String {
        let file = self
            .h5
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let (n, m, k) = (self.nodes, self.cells, self.nodes_per_cell);
        let topo = if k == 6 { "Triangle_6" } else { "Triangle" };
        let alpha = self.column("alpha");
        let mut grids = String::new();
        for (step, row) in self.rows.iter().enumerate() {
            let g = field_group(step);
            let a = alpha.map_or(f64::NAN, |i| row[i]);
            grids += &format!(
                "      <Grid Name=\"step {step}\" GridType=\"Uniform\">\n        <Time Value=\"{step}\"/>\n        <Information Name=\"alpha\" Value=\"{a:.17e}\"/>\n        <Topology Reference=\"/Xdmf/Domain/Topology[1]\"/>\n        <Geometry Reference=\"/Xdmf/Domain/Geometry[1]\"/>\n        <Attribute Name=\"displacement\" AttributeType=\"Vector\" Center=\"Node\">\n          <DataItem Dimensions=\"{n} 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{file}:/{g}/displacement</DataItem>\n        </Attribute>\n        <Attribute Name=\"pressure\" AttributeType=\"Scalar\" Center=\"Node\">\n          <DataItem Dimensions=\"{n}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{file}:/{g}/pressure</DataItem>\n        </Attribute>\n        <Attribute Name=\"alpha\" AttributeType=\"Scalar\" Center=\"Grid\">\n          <DataItem Dimensions=\"1\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">{a:.17e}</DataItem>\n        </Attribute>\n      </Grid>\n"
            );
        }
        format!(
            "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n  <Domain>\n    <Topology TopologyType=\"{topo}\" NumberOfElements=\"{m}\">\n      <DataItem Dimensions=\"{m} {k}\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">{file}:/mesh/topology</DataItem>\n    </Topology>\n    <Geometry GeometryType=\"XY\">\n      <DataItem Dimensions=\"{n} 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{file}:/mesh/geometry</DataItem>\n    </Geometry>\n    <Grid Name=\"branch\" GridType=\"Collection\" CollectionType=\"Temporal\">\n{grids}    </Grid>\n  </Domain>\n</Xdmf>\n"
        )
    }
}

fn append_row(
    file: &hdf5::File,
    group: &str,
    columns: &[Column],
    row: &[f64],
    at: usize,
) -> hdf5::Result<()> {
    for (c, v) in columns.iter().zip(row) {
        let d = file.dataset(&format!("{group}/{}", c.name))?;
        d.resize(at + 1)?;
        if c.integer {
            d.write_slice(&[*v as i64], at..at + 1)?;
        } else {
            d.write_slice(&[*v], at..at + 1)?;
        }
    }
    Ok(())
}

fn write_attribute(file: &hdf5::File, name: &str, value: &Value) -> hdf5::Result<()> {
    if file.attr_names()?.iter().any(|n| n == name) {
        file.delete_attr(name)?;
    }
    match value {
        Value::Real(v) => file.new_attr::<f64>().create(name)?.write_scalar(v),
        Value::Integer(v) => file.new_attr::<i64>().create(name)?.write_scalar(v),
        Value::Text(t) => {
            let s = VarLenUnicode::from_str(t)
                .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
            file.new_attr::<VarLenUnicode>()
                .create(name)?
                .write_scalar(&s)
        }
    }
}

fn read_integer(file: &hdf5::File, name: &str) -> hdf5::Result<i64> {
    file.attr(name)?.read_scalar::<i64>()
}

fn read_attribute(file: &hdf5::File, name: &str) -> hdf5::Result<Value> {
    let a = file.attr(name)?;
    let td = a.dtype()?.to_descriptor()?;
    Ok(match td {
        hdf5::types::TypeDescriptor::Integer(_) | hdf5::types::TypeDescriptor::Unsigned(_) => {
            Value::Integer(a.read_scalar::<i64>()?)
        }
        hdf5::types::TypeDescriptor::Float(_) => Value::Real(a.read_scalar::<f64>()?),
        _ => Value::Text(a.read_scalar::<VarLenUnicode>()?.as_str().to_string()),
    })
}

impl Stored {
    /// The attribute `name`, if stored.
    pub fn attribute(&self, name: &str) -> Option<&Value> {
        attribute_in(&self.attributes, name)
    }
}

/// The attribute `name` of a run file's attribute list.
pub fn attribute_in<'a>(attributes: &'a [(String, Value)], name: &str) -> Option<&'a Value> {
    attributes.iter().find(|(n, _)| n == name).map(|(_, v)| v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> Layout {
        Layout {
            steps: vec![Column::integer("step"), Column::real("alpha")],
            events: vec![Column::real("alpha")],
            spectrum: 4,
        }
    }

    #[test]
    fn steps_written_read_back_and_cut_to_the_completed_ones() {
        let dir = std::env::temp_dir().join(format!("restube-branch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let stem = dir.join("run");
        let nodes = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        let cells = vec![vec![0, 1, 2]];
        let attrs = [
            ("potential", Value::Text("parabolic".into())),
            ("ratio", Value::Real(2.0)),
            ("m", Value::Integer(8)),
        ];
        let mut f = BranchFile::create(
            &stem,
            &RunMesh {
                nodes: &nodes,
                cells: &cells,
            },
            &attrs,
            layout(),
        )
        .unwrap();
        let u = [[0.1, 0.0], [0.0, 0.2], [0.3, 0.3]];
        let p = [1.0, 2.0, 3.0];
        for (i, a) in [2.5, 2.4, 2.3].iter().enumerate() {
            let raw = vec![*a; 5];
            f.append(
                &[i as f64, *a],
                &[0.0, 1.0, *a],
                &StepFields {
                    displacement: &u,
                    pressure: &p,
                    raw: vec![("state", &raw)],
                },
            )
            .unwrap();
        }
        f.add_event(&[2.25]).unwrap();
        f.set_attribute("stop", &Value::Text("alpha_max".into()))
            .unwrap();
        let x = std::fs::read_to_string(f.xdmf_path()).unwrap();
        assert!(
            x.contains("CollectionType=\"Temporal\"")
                && x.contains("run.h5:/fields/000002/displacement")
        );
        assert!(
            x.contains("2.29999999999999982e0"),
            "alpha at full precision: {x}"
        );
        let csv = std::fs::read_to_string(f.csv_path()).unwrap();
        assert_eq!(csv.lines().next(), Some("step,alpha"));
        assert!(csv.lines().nth(1).unwrap().starts_with("0,2.5e0"), "{csv}");
        // A step whose write was cut short (columns extended, completed_steps not): dropped.
        {
            let h = hdf5::File::open_rw(f.h5_path()).unwrap();
            append_row(&h, "steps", &layout().steps, &[3.0, 2.2], 3).unwrap();
            h.create_group("fields/000003").unwrap();
        }
        let (g, stored) = BranchFile::open(&stem, layout()).unwrap();
        assert_eq!(g.steps(), 3);
        assert_eq!(
            stored.steps,
            vec![vec![0.0, 2.5], vec![1.0, 2.4], vec![2.0, 2.3]]
        );
        assert_eq!(stored.spectra[2], vec![0.0, 1.0, 2.3, 0.0]);
        assert_eq!(stored.events, vec![vec![2.25]]);
        assert_eq!(stored.attribute("m"), Some(&Value::Integer(8)));
        assert_eq!(
            stored.attribute("potential"),
            Some(&Value::Text("parabolic".into()))
        );
        assert_eq!(
            stored.attribute("stop"),
            Some(&Value::Text("alpha_max".into()))
        );
        assert_eq!(g.read_raw(1, "state").unwrap(), vec![2.4; 5]);
        let h = hdf5::File::open(g.h5_path()).unwrap();
        assert!(!h.link_exists("fields/000003"));
        assert_eq!(
            h.dataset("steps/step").unwrap().read_raw::<i64>().unwrap(),
            vec![0, 1, 2]
        );
    }
}
