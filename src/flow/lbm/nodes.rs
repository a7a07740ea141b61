//! Fluid nodes only: the sparse storage of a lattice and its neighbour table.
//!
//! A packing at ε 0.4–0.8 leaves 20–60 % of a dense grid solid; those cells are never stored.
//! Fluid nodes are numbered in lexicographic order (x fastest, z slowest) so that a z-plane is
//! one contiguous range and the neighbours of consecutive nodes are near each other in memory.
//!
//! Populations live in an array-of-structures-of-arrays: blocks of [`LANES`] nodes, each block
//! holding the 19 directions one after another, [`LANES`] values each. A block is the unit of
//! work (gathered into a small local buffer, collided lane by lane so the compiler vectorises the
//! arithmetic) and the unit of parallel splitting, so every thread writes whole blocks it owns.
//!
//! The neighbour table stores, for each node and moving direction `i`, the *slot* (index into
//! the population array) that the pull-streaming step reads: `f_i(x, t+1) = f*_i(x − c_i, t)`.
//! Where `x − c_i` is solid, the slot is the node's own `f*_ī` (halfway bounce-back: the wall
//! sits midway between the fluid node and the solid cell, Ladd 1994), so the streaming loop has
//! no branch. Links that leave the domain through an open face are also pointed at the node's
//! own `f*_ī` and listed in [`Nodes::open_links`] for the boundary condition to finish.

use super::lattice::{C, HALF, Q, opposite};
use crate::error::{Error, Result};
use rayon::prelude::*;

/// Nodes per block (see the module docs). 32 lanes of f64 are four cache lines per direction.
pub const LANES: usize = 32;

/// Values per block in the population array.
pub const BLOCK_LEN: usize = Q * LANES;

/// The solid/fluid cells of a box of `dims = [nx, ny, nz]` cells, flow along z.
///
/// Invariants: `fluid.len() == nx·ny·nz`, cell `(x, y, z)` at index `(z·ny + y)·nx + x`.
/// Along a periodic axis the last cell neighbours the first. Along x and y otherwise the
/// outside is a wall; along z otherwise the faces `z = −½` and `z = nz − ½` are open (the inlet
/// and the outlet, where a boundary condition imposes a pressure or a velocity).
#[derive(Clone, Debug)]
pub struct LatticeGeometry {
    pub dims: [usize; 3],
    pub fluid: Vec<bool>,
    pub periodic: [bool; 3],
}

impl LatticeGeometry {
    /// Linear index of cell (x, y, z).
    pub fn index(&self, x: usize, y: usize, z: usize) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
}

/// Which open face a link crosses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// z = −½ (populations entering with c_z = +1).
    Inlet,
    /// z = nz − ½ (populations entering with c_z = −1).
    Outlet,
}

/// A population that enters the domain through an open face: direction `dir` at `node`.
#[derive(Clone, Copy, Debug)]
pub struct OpenLink {
    pub node: u32,
    pub dir: u8,
    pub face: Face,
}

/// The sparse lattice: fluid nodes, their cells and the streaming table.
#[derive(Clone, Debug)]
pub struct Nodes {
    pub dims: [usize; 3],
    pub periodic: [bool; 3],
    /// Number of fluid nodes (the last block is padded up to [`LANES`]).
    pub n: usize,
    pub blocks: usize,
    /// Cell index of each node (x fastest, z slowest), strictly increasing.
    pub cell: Vec<u32>,
    /// Streaming slots: `src[(b·(Q−1) + i − 1)·LANES + l]` for direction `i ≥ 1` of lane `l` of
    /// block `b`. Padding lanes point at their own opposite slot (they stay at rest).
    pub src: Vec<u32>,
    /// Links through the open faces, sorted by node.
    pub open_links: Vec<OpenLink>,
    /// `open_links[link_start[b]..link_start[b + 1]]` belong to block `b`.
    pub link_start: Vec<u32>,
    /// Nodes of z-plane `z` are `plane_start[z]..plane_start[z + 1]`.
    pub plane_start: Vec<u32>,
}

/// Slot of direction `i` of node `n` in the population array.
#[inline]
pub fn slot(n: usize, i: usize) -> usize {
    (n / LANES) * BLOCK_LEN + i * LANES + n % LANES
}

impl Nodes {
    /// Builds the fluid-node table of `g`. Errors when the lattice is too large for the 32-bit
    /// slots (over ~226 million fluid nodes: the Palabos deck is the route beyond that).
    pub fn build(g: &LatticeGeometry) -> Result<Nodes> {
        let [nx, ny, nz] = g.dims;
        let cells = g.cells();
        if g.fluid.len() != cells {
            return Err(Error::Internal(format!(
                "lattice of {cells} cells given {} flags",
                g.fluid.len()
            )));
        }
        let n = g.fluid.iter().filter(|f| **f).count();
        let blocks = n.div_ceil(LANES);
        if (blocks * BLOCK_LEN) as u64 >= u32::MAX as u64 || cells as u64 >= u32::MAX as u64 {
            return Err(Error::input(
                "--dx-mm",
                format!(
                    "{n} fluid nodes in {cells} cells exceed what one machine's solver addresses"
                ),
                "coarsen --dx-mm, cut a smaller --section-mm/--box-mm, or write a --palabos-deck for MPI",
            ));
        }
        let mut node_of = vec![u32::MAX; cells];
        let mut cell = Vec::with_capacity(n);
        let mut plane_start = Vec::with_capacity(nz + 1);
        for z in 0..nz {
            plane_start.push(cell.len() as u32);
            let base = z * nx * ny;
            for c in base..base + nx * ny {
                if g.fluid[c] {
                    node_of[c] = cell.len() as u32;
                    cell.push(c as u32);
                }
            }
        }
        plane_start.push(cell.len() as u32);
        let coords = |c: usize| (c % nx, (c / nx) % ny, c / (nx * ny));
        // Where the population arriving at cell (x, y, z) along c_i comes from.
        let upstream = |x: usize, y: usize, z: usize, i: usize| -> Source {
            let d = C[i];
            let mut p = [
                x as i64 - d[0] as i64,
                y as i64 - d[1] as i64,
                z as i64 - d[2] as i64,
            ];
            for a in 0..3 {
                let len = g.dims[a] as i64;
                if p[a] < 0 || p[a] >= len {
                    if g.periodic[a] {
                        p[a] = p[a].rem_euclid(len);
                    } else if a == 2 {
                        return Source::Open(if p[2] < 0 { Face::Inlet } else { Face::Outlet });
                    } else {
                        return Source::Wall;
                    }
                }
            }
            let c = g.index(p[0] as usize, p[1] as usize, p[2] as usize);
            match node_of[c] {
                u32::MAX => Source::Wall,
                m => Source::Node(m as usize),
            }
        };
        let mut src = vec![0u32; blocks * (Q - 1) * LANES];
        let per_block: Vec<Vec<OpenLink>> = src
            .par_chunks_mut((Q - 1) * LANES)
            .enumerate()
            .map(|(b, chunk)| {
                let mut links = Vec::new();
                for l in 0..LANES {
                    let node = b * LANES + l;
                    for i in 1..Q {
                        let own_opposite = slot(node, opposite(i)) as u32;
                        chunk[(i - 1) * LANES + l] = if node >= n {
                            own_opposite
                        } else {
                            let (x, y, z) = coords(cell[node] as usize);
                            match upstream(x, y, z, i) {
                                Source::Node(m) => slot(m, i) as u32,
                                Source::Wall => own_opposite,
                                Source::Open(face) => {
                                    links.push(OpenLink {
                                        node: node as u32,
                                        dir: i as u8,
                                        face,
                                    });
                                    own_opposite
                                }
                            }
                        };
                    }
                }
                links.sort_by_key(|k| (k.node, k.dir));
                links
            })
            .collect();
        let mut open_links = Vec::new();
        let mut link_start = Vec::with_capacity(blocks + 1);
        for links in per_block {
            link_start.push(open_links.len() as u32);
            open_links.extend(links);
        }
        link_start.push(open_links.len() as u32);
        debug_assert!(HALF * 2 + 1 == Q);
        Ok(Nodes {
            dims: g.dims,
            periodic: g.periodic,
            n,
            blocks,
            cell,
            src,
            open_links,
            link_start,
            plane_start,
        })
    }

    /// Length of a population array.
    pub fn slots(&self) -> usize {
        self.blocks * BLOCK_LEN
    }

    /// (x, y, z) of node `n`.
    pub fn coords(&self, n: usize) -> [usize; 3] {
        let c = self.cell[n] as usize;
        let [nx, ny, _] = self.dims;
        [c % nx, (c / nx) % ny, c / (nx * ny)]
    }

    /// Bytes held per fluid node (two population arrays of `bytes_per_value` and the table).
    pub fn bytes_per_node(bytes_per_value: usize) -> usize {
        2 * Q * bytes_per_value + (Q - 1) * 4 + 4
    }
}

enum Source {
    Node(usize),
    Wall,
    Open(Face),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_periodic_box_streams_into_itself_and_walls_bounce_back() {
        // 3 × 2 × 4 cells, one solid cell, periodic in x, walls in y, open in z.
        let dims = [3, 2, 4];
        let mut fluid = vec![true; 24];
        let g0 = LatticeGeometry {
            dims,
            fluid: fluid.clone(),
            periodic: [true, false, false],
        };
        fluid[g0.index(1, 1, 2)] = false;
        let g = LatticeGeometry { fluid, ..g0 };
        let nodes = Nodes::build(&g).unwrap();
        assert_eq!(nodes.n, 23);
        assert_eq!(nodes.plane_start, vec![0, 6, 12, 17, 23]);
        let node_at = |x, y, z| {
            nodes
                .cell
                .iter()
                .position(|&c| c as usize == g.index(x, y, z))
                .unwrap()
        };
        let read = |n: usize, i: usize| {
            nodes.src[((n / LANES) * (Q - 1) + i - 1) * LANES + n % LANES] as usize
        };
        // +x from x = 0 wraps to x = 2 (periodic).
        let n = node_at(0, 0, 1);
        assert_eq!(read(n, 10), slot(node_at(2, 0, 1), 10));
        // −y at y = 1 comes from y = 2: outside, a wall → own opposite slot.
        let n = node_at(0, 1, 1);
        assert_eq!(read(n, 2), slot(n, 11));
        // From the solid cell (1, 1, 2) into (1, 0, 2) along −y... c = (0,−1,0) from (1,1,2).
        let n = node_at(1, 0, 2);
        assert_eq!(read(n, 2), slot(n, 11));
        // +z at z = 0 enters through the inlet; −z at z = 3 through the outlet.
        let inlet = nodes
            .open_links
            .iter()
            .filter(|l| l.face == Face::Inlet)
            .count();
        let outlet = nodes
            .open_links
            .iter()
            .filter(|l| l.face == Face::Outlet)
            .count();
        // Each of the 6 cells of a face receives 5 directions with c_z = ±1, less those from
        // outside the y walls (2 per cell on y = 0 and y = 1 rows: the ±y edges).
        assert_eq!(inlet, 6 * 5 - 6);
        assert_eq!(outlet, 6 * 5 - 6);
    }
}
