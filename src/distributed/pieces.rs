//! A mesh read by one rank and sent out in pieces: rank 0 holds the whole mesh (e.g. a Gmsh
//! file it read), partitions it (recursive coordinate bisection, or any [`Partition`] it is
//! given), extracts each rank's piece (its cells plus one ghost layer, [`LocalMesh::extract`])
//! and sends it; every other rank only ever holds its piece. Collective.

use super::DistributedError;
use crate::mesh::local::Words;
use crate::mesh::{LocalMesh, Mesh, MeshError, Partition};
use crate::petsc::Petsc;
use mpi::point_to_point::{Destination, Source};
use mpi::traits::Communicator;

/// How rank 0 splits the whole mesh.
pub type Partitioner = fn(&Mesh, usize) -> Result<Partition, MeshError>;

/// This rank's piece of `whole` (`Some` on rank 0 only: the mesh, or the error reading it),
/// partitioned on rank 0 by `partitioner` into one part per rank. An error on rank 0 (reading,
/// partitioning) is an error on every rank. Collective.
pub fn distribute(
    petsc: &Petsc,
    whole: Option<Result<Mesh, MeshError>>,
    partitioner: Partitioner,
) -> Result<LocalMesh, DistributedError> {
    let (rank, size) = (petsc.rank(), petsc.size() as usize);
    let comm = petsc.comm();
    let pieces = match (rank, whole) {
        (0, Some(Ok(mesh))) => partitioner(&mesh, size)
            .and_then(|partition| {
                (0..size)
                    .map(|p| LocalMesh::extract(&mesh, &partition, p))
                    .collect::<Result<Vec<_>, _>>()
            })
            .map_err(|e| e.to_string()),
        (0, Some(Err(e))) => Err(e.to_string()),
        (0, None) => Err("rank 0 was given no mesh to distribute".into()),
        _ => Ok(Vec::new()),
    };
    let status = pieces.as_ref().map(|_| ()).map_err(|e| e.clone());
    if let Some((rank, why)) = petsc.agree(status) {
        return Err(DistributedError::Layout(format!("rank {rank}: {why}")));
    }
    let mine: Result<LocalMesh, String> = if rank == 0 {
        let mut pieces = pieces.unwrap_or_default().into_iter();
        let mine = pieces.next();
        for (q, piece) in pieces.enumerate() {
            let w = piece.to_words();
            let to = comm.process_at_rank(q as i32 + 1);
            to.send(&w.ints[..]);
            to.send(&w.reals[..]);
        }
        mine.ok_or_else(|| "no piece for rank 0".to_string())
    } else {
        let from = comm.process_at_rank(0);
        let (ints, _) = from.receive_vec::<u64>();
        let (reals, _) = from.receive_vec::<f64>();
        LocalMesh::from_words(&Words { ints, reals }).map_err(|e| e.to_string())
    };
    match petsc.agree(mine.as_ref().map(|_| ()).map_err(Clone::clone)) {
        None => mine.map_err(DistributedError::Layout),
        Some((rank, why)) => Err(DistributedError::Layout(format!("rank {rank}: {why}"))),
    }
}
