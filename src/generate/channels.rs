//! Straight channels with analytic flow solutions: the plane slit, the square duct and the circular
//! tube. The flow axis is x; walls are solid voxel layers, so with halfway bounce-back the walls sit
//! half a voxel outside the last pore voxel and the channel width equals the pore voxel count.

use ndarray::Array3;

/// A plane slit: `aperture` pore voxels between two solid walls `wall` voxels thick, normal to z.
/// Shape `(nz, ny, nx) = (aperture + 2·wall, ny, nx)`. Labels: 0 pore, 1 solid.
pub fn slit(aperture: usize, nx: usize, ny: usize, wall: usize) -> Array3<u8> {
    let nz = aperture + 2 * wall;
    Array3::from_shape_fn((nz, ny, nx), |(z, _, _)| u8::from(z < wall || z >= wall + aperture))
}

/// A square duct of `side` × `side` pore voxels along x, walled on y and z.
pub fn square_duct(side: usize, length: usize, wall: usize) -> Array3<u8> {
    let n = side + 2 * wall;
    Array3::from_shape_fn((n, n, length), |(z, y, _)| {
        u8::from(z < wall || z >= wall + side || y < wall || y >= wall + side)
    })
}

/// A circular tube of `radius` voxels along x: a voxel is pore when its centre is within `radius`
/// of the axis. The cross-section is `2·ceil(radius) + 2·wall` voxels wide.
pub fn circular_tube(radius: f64, length: usize, wall: usize) -> Array3<u8> {
    let n = 2 * radius.ceil() as usize + 2 * wall;
    let c = n as f64 / 2.0;
    Array3::from_shape_fn((n, n, length), |(z, y, _)| {
        let dy = y as f64 + 0.5 - c;
        let dz = z as f64 + 0.5 - c;
        u8::from(dy * dy + dz * dz > radius * radius)
    })
}

/// Porosity of a slit/duct/tube cross-section in the continuum: pore area over domain area.
pub fn tube_continuum_porosity(radius: f64, wall: usize) -> f64 {
    let n = 2.0 * radius.ceil() + 2.0 * wall as f64;
    std::f64::consts::PI * radius * radius / (n * n)
}
