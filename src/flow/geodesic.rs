//! The shortest pore-space path through the sample: a Dijkstra distance through the fluid
//! voxels, from every fluid cell of the bottom plane of the sample to the top plane.
//!
//! Steps are the D3Q19 links (6 faces of length dx, 12 edges of √2·dx), the same connectivity
//! the lattice Boltzmann solver streams along. Such a graph measures a path along a link
//! exactly and overestimates other directions: by at most 8.2 % within ±45° of the flow axis in
//! a plane of links (worst at 22.5°), up to 22 % along a body diagonal. Pore paths run mostly
//! along the flow, so this is a close upper bound on the continuum shortest path.

use super::lbm::lattice::{C, Q};
use super::voxels::{FLUID, Voxels};
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Pore-space path lengths through the sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Geodesic {
    /// Shortest fluid path from the bottom plane to the top plane of the sample, m.
    pub shortest_m: f64,
    /// Distance between those planes (cell centres), m.
    pub straight_m: f64,
    /// shortest / straight.
    pub tortuosity_shortest: f64,
    /// Mean over the top plane's reachable fluid cells of (distance / straight).
    pub tortuosity_mean: f64,
    /// Top-plane fluid cells reached.
    pub reached: usize,
}

/// Dijkstra through the sample's fluid cells; `None` when no fluid path joins the two planes.
pub fn shortest_path(v: &Voxels) -> Option<Geodesic> {
    let [nx, ny, _] = v.dims;
    let [z0, z1] = v.sample_z;
    let ns = z1 - z0;
    if ns < 2 {
        return None;
    }
    let plane = nx * ny;
    let base = z0 * plane;
    let cells = ns * plane;
    let fluid = |c: usize| v.state[base + c] == FLUID;
    let mut dist = vec![f32::INFINITY; cells];
    let mut heap = BinaryHeap::new();
    for c in 0..plane {
        if fluid(c) {
            dist[c] = 0.0;
            heap.push(Reverse((0u32, c as u32)));
        }
    }
    let steps: Vec<(i64, i64, i64, f32)> = C
        .iter()
        .take(Q)
        .skip(1)
        .map(|d| {
            let len = ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) as f32).sqrt();
            (d[0] as i64, d[1] as i64, d[2] as i64, len)
        })
        .collect();
    while let Some(Reverse((bits, c))) = heap.pop() {
        let d = f32::from_bits(bits);
        let c = c as usize;
        if d > dist[c] {
            continue;
        }
        let (x, y, z) = ((c % nx) as i64, ((c / nx) % ny) as i64, (c / plane) as i64);
        for &(sx, sy, sz, len) in &steps {
            let (a, b, e) = (x + sx, y + sy, z + sz);
            if a < 0 || b < 0 || e < 0 || a >= nx as i64 || b >= ny as i64 || e >= ns as i64 {
                continue;
            }
            let m = (e as usize * ny + b as usize) * nx + a as usize;
            if !fluid(m) {
                continue;
            }
            let nd = d + len;
            if nd < dist[m] {
                dist[m] = nd;
                // Non-negative f32 bits order like the numbers.
                heap.push(Reverse((nd.to_bits(), m as u32)));
            }
        }
    }
    let top = &dist[(ns - 1) * plane..];
    let reached: Vec<f64> = top
        .iter()
        .filter(|d| d.is_finite())
        .map(|d| *d as f64)
        .collect();
    if reached.is_empty() {
        return None;
    }
    let straight = (ns - 1) as f64;
    let shortest = reached.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = reached.iter().sum::<f64>() / reached.len() as f64;
    Some(Geodesic {
        shortest_m: shortest * v.dx_m,
        straight_m: straight * v.dx_m,
        tortuosity_shortest: shortest / straight,
        tortuosity_mean: mean / straight,
        reached: reached.len(),
    })
}
