//! Gmsh MSH 4.1 input and output.
//!
//! Reading uses the `mshio` crate for nodes, entities and elements, plus a small parser of the
//! `$PhysicalNames` section (which mshio skips). The wall is every 3-node triangle (`Tri3`) of a
//! 2-D entity; facets are the 2-node lines (`Lin2`) of curves in physical groups named `inner`,
//! `outer` (and `cut_start`, `cut_end` for sectors). Coordinates must lie in the plane z = 0.
//! Vertices no triangle uses (such as a circle's centre point) are dropped. Triangles come back
//! counter-clockwise: Gmsh orients them by the surface normal, so if every one is clockwise all are
//! flipped; a mixture is left as it is for [`super::validate`] to report.
//!
//! Writing produces ASCII MSH 4.1 with one physical group per face and one for the wall, so a
//! generated mesh written and read back is the same mesh (same vertices, cells and facets). The
//! sector description (`k`, cut condition) is not stored: set [`Mesh::sector`] after reading.

use super::{signed_area, BoundaryTag, Facet, Mesh, MeshError};
use mshio::ElementType;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// Reads a mesh from an MSH 4.1 file (ASCII or binary).
pub fn read_msh(path: &Path) -> Result<Mesh, MeshError> {
    let bytes = std::fs::read(path).map_err(|e| MeshError::Read {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    parse_msh(&bytes).map_err(|e| match e {
        MeshError::Msh(reason) => MeshError::Read {
            path: path.display().to_string(),
            reason,
        },
        other => other,
    })
}

/// Parses the bytes of an MSH 4.1 file.
pub fn parse_msh(bytes: &[u8]) -> Result<Mesh, MeshError> {
    let names = physical_names(bytes)?;
    let msh = mshio::parse_msh_bytes(bytes)
        .map_err(|e| MeshError::Msh(format!("not a valid MSH 4.1 file: {e}")))?;
    let entities = msh
        .data
        .entities
        .as_ref()
        .ok_or_else(|| MeshError::Msh("no $Entities section".into()))?;
    let nodes = msh
        .data
        .nodes
        .as_ref()
        .ok_or_else(|| MeshError::Msh("no $Nodes section".into()))?;
    let elements = msh
        .data
        .elements
        .as_ref()
        .ok_or_else(|| MeshError::Msh("no $Elements section".into()))?;

    // Curve entity tag -> boundary tag, through the physical groups' names.
    let mut curve_face: HashMap<i32, BoundaryTag> = HashMap::new();
    for c in &entities.curves {
        for ptag in &c.physical_tags {
            if let Some(t) = names
                .get(&(1, *ptag))
                .and_then(|n| BoundaryTag::from_name(n))
            {
                curve_face.insert(c.tag, t);
            }
        }
    }

    // Node tag -> index in reading order.
    let mut points: Vec<[f64; 2]> = Vec::with_capacity(nodes.num_nodes as usize);
    let mut index_of_tag: HashMap<u64, usize> = HashMap::with_capacity(nodes.num_nodes as usize);
    let mut next_tag = nodes.min_node_tag;
    for block in &nodes.node_blocks {
        let base = points.len();
        let mut tags: Vec<(u64, usize)> = match &block.node_tags {
            Some(map) => map.iter().map(|(&t, &i)| (t, i)).collect(),
            None => (0..block.nodes.len())
                .map(|i| (next_tag + i as u64, i))
                .collect(),
        };
        tags.sort_unstable();
        next_tag += block.nodes.len() as u64;
        for (t, i) in tags {
            index_of_tag.insert(t, base + i);
        }
        for n in &block.nodes {
            if n.z.abs() > 1e-12 * (1.0 + n.x.abs() + n.y.abs()) {
                return Err(MeshError::Msh(format!(
                    "node at ({}, {}, {}) is not in the plane z = 0",
                    n.x, n.y, n.z
                )));
            }
            points.push([n.x, n.y]);
        }
    }
    let lookup = |t: &u64| {
        index_of_tag
            .get(t)
            .copied()
            .ok_or_else(|| MeshError::Msh(format!("element refers to unknown node tag {t}")))
    };

    let mut cells = Vec::new();
    let mut facets = Vec::new();
    for block in &elements.element_blocks {
        match (block.entity_dim, block.element_type) {
            (2, ElementType::Tri3) => {
                for e in &block.elements {
                    cells.push([
                        lookup(&e.nodes[0])?,
                        lookup(&e.nodes[1])?,
                        lookup(&e.nodes[2])?,
                    ]);
                }
            }
            (2, other) => {
                return Err(MeshError::Msh(format!(
                    "unsupported surface element {other:?}: mesh the wall with 3-node triangles"
                )))
            }
            (1, ElementType::Lin2) => {
                if let Some(&tag) = curve_face.get(&block.entity_tag) {
                    for e in &block.elements {
                        facets.push(Facet {
                            vertices: [lookup(&e.nodes[0])?, lookup(&e.nodes[1])?],
                            tag,
                        });
                    }
                }
            }
            _ => {}
        }
    }
    if cells.is_empty() {
        return Err(MeshError::Msh(
            "no 3-node triangles: is the wall in a physical surface group?".into(),
        ));
    }

    // Drop vertices no cell uses, keeping the order of the others.
    let mut new_index = vec![usize::MAX; points.len()];
    for t in &cells {
        for &v in t {
            new_index[v] = 0;
        }
    }
    let mut kept = Vec::with_capacity(points.len());
    for (v, p) in points.iter().enumerate() {
        if new_index[v] == 0 {
            new_index[v] = kept.len();
            kept.push(*p);
        }
    }
    for t in cells.iter_mut() {
        t.iter_mut().for_each(|v| *v = new_index[*v]);
    }
    for f in facets.iter_mut() {
        for v in f.vertices.iter_mut() {
            if new_index[*v] == usize::MAX {
                return Err(MeshError::Msh(format!(
                    "facet on '{}' uses a node of no triangle",
                    f.tag.name()
                )));
            }
            *v = new_index[*v];
        }
    }
    let clockwise = cells
        .iter()
        .filter(|t| signed_area(&[kept[t[0]], kept[t[1]], kept[t[2]]]) < 0.0)
        .count();
    if clockwise == cells.len() {
        cells.iter_mut().for_each(|t| t.swap(1, 2));
    }
    Ok(Mesh {
        points: kept,
        cells,
        facets,
        sector: None,
    })
}

/// `(dim, tag) -> name` from the `$PhysicalNames` section (ASCII in both MSH encodings).
fn physical_names(bytes: &[u8]) -> Result<HashMap<(i32, i32), String>, MeshError> {
    let mut names = HashMap::new();
    let Some(start) = find(bytes, b"$PhysicalNames") else {
        return Ok(names);
    };
    let end = find(&bytes[start..], b"$EndPhysicalNames")
        .ok_or_else(|| MeshError::Msh("$PhysicalNames has no $EndPhysicalNames".into()))?;
    let text = String::from_utf8_lossy(&bytes[start..start + end]);
    for line in text.lines().skip(2) {
        let mut it = line.trim().splitn(3, char::is_whitespace);
        let (Some(d), Some(t), Some(n)) = (it.next(), it.next(), it.next()) else {
            continue;
        };
        let (Ok(d), Ok(t)) = (d.parse::<i32>(), t.parse::<i32>()) else {
            return Err(MeshError::Msh(format!("bad $PhysicalNames line '{line}'")));
        };
        names.insert((d, t), n.trim().trim_matches('"').to_string());
    }
    Ok(names)
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The faces a mesh has facets on, in a fixed order, with their curve / physical tags (1, 2, ...).
fn faces_present(mesh: &Mesh) -> Vec<BoundaryTag> {
    let all = [
        BoundaryTag::Inner,
        BoundaryTag::Outer,
        BoundaryTag::CutStart,
        BoundaryTag::CutEnd,
    ];
    all.into_iter()
        .filter(|t| mesh.facets.iter().any(|f| f.tag == *t))
        .collect()
}

/// The mesh as ASCII MSH 4.1 text.
pub fn to_msh_string(mesh: &Mesh) -> String {
    const WALL: usize = 100;
    let faces = faces_present(mesh);
    let n = mesh.num_vertices();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &mesh.points {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let mut s = String::with_capacity(64 * (n + mesh.num_cells()));
    s.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n");
    let _ = writeln!(s, "{}", faces.len() + 1);
    for (i, f) in faces.iter().enumerate() {
        let _ = writeln!(s, "1 {} \"{}\"", i + 1, f.name());
    }
    let _ = writeln!(
        s,
        "2 {WALL} \"wall\"\n$EndPhysicalNames\n$Entities\n0 {} 1 0",
        faces.len()
    );
    for i in 0..faces.len() {
        let _ = writeln!(
            s,
            "{} {} {} 0 {} {} 0 1 {} 0",
            i + 1,
            lo[0],
            lo[1],
            hi[0],
            hi[1],
            i + 1
        );
    }
    let curves: Vec<String> = (1..=faces.len()).map(|i| i.to_string()).collect();
    let _ = writeln!(
        s,
        "1 {} {} 0 {} {} 0 1 {WALL} {} {}",
        lo[0],
        lo[1],
        hi[0],
        hi[1],
        faces.len(),
        curves.join(" ")
    );
    let _ = writeln!(s, "$EndEntities\n$Nodes\n1 {n} 1 {n}\n2 1 0 {n}");
    for v in 0..n {
        let _ = writeln!(s, "{}", v + 1);
    }
    for p in &mesh.points {
        let _ = writeln!(s, "{} {} 0", p[0], p[1]);
    }
    let total = mesh.facets.len() + mesh.num_cells();
    let _ = writeln!(
        s,
        "$EndNodes\n$Elements\n{} {total} 1 {total}",
        faces.len() + 1
    );
    let mut tag = 1;
    for (i, face) in faces.iter().enumerate() {
        let on: Vec<&Facet> = mesh.facets.iter().filter(|f| f.tag == *face).collect();
        let _ = writeln!(s, "1 {} 1 {}", i + 1, on.len());
        for f in on {
            let _ = writeln!(s, "{tag} {} {}", f.vertices[0] + 1, f.vertices[1] + 1);
            tag += 1;
        }
    }
    let _ = writeln!(s, "2 1 2 {}", mesh.num_cells());
    for t in &mesh.cells {
        let _ = writeln!(s, "{tag} {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        tag += 1;
    }
    s.push_str("$EndElements\n");
    s
}

/// Writes the mesh as ASCII MSH 4.1.
pub fn write_msh(mesh: &Mesh, path: &Path) -> Result<(), MeshError> {
    std::fs::write(path, to_msh_string(mesh)).map_err(|e| MeshError::Write {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}
