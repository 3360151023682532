//! rockvox's discrete-element engine: spheres with linear or Hertz–Mindlin contacts, Coulomb
//! friction, local and viscous damping, planar walls (fixed, moving or servo-controlled) and
//! periodic axes; packs from mesh sizes and mixtures; compaction between fracture walls with stress
//! records. SI units throughout (m, kg, s, N, Pa); unit parsing is the caller's.
//!
//! ```
//! use rockvox_dem::{Domain, Material, Settings, System, Wall};
//! // A sand grain dropped from 0.1 µm onto a rock floor comes to rest on it, pressed in by
//! // its weight over the contact stiffness: δ = m g / k_n.
//! let domain = Domain { lo: [0.0; 3], hi: [1e-2; 3], periodic: [false; 3] };
//! let settings = Settings { gravity: [0.0, 0.0, -9.81], ..Settings::default() };
//! let (sand, rock) = (Material::named("sand").unwrap(), Material::named("rock").unwrap());
//! let mut sys = System::new(domain, vec![sand.clone(), rock.clone()], settings).unwrap();
//! let r = 3e-4;
//! sys.add_grain([5e-3, 5e-3, r + 1e-7], r, 0).unwrap();
//! sys.add_wall(Wall::horizontal(0.0, true, 1)).unwrap();
//! sys.run(20_000).unwrap();
//! let (kn, _) = rockvox_dem::linear::wall_stiffness(r, &sand, &rock);
//! let sag = sys.grains.mass[0] * 9.81 / kn;
//! let z = sys.grains.pos[0][2];
//! assert!((z - (r - sag)).abs() < 1e-3 * sag, "z = {z}, expected {}", r - sag);
//! ```

pub mod compaction;
pub mod contact;
pub mod deposition;
pub mod domain;
pub mod error;
pub mod half_space;
pub mod hertz_mindlin;
pub mod huitt_mcglothlin;
pub mod linear;
pub mod love_weber;
pub mod material;
pub mod mesh;
pub mod neighbour;
pub mod packing;
pub mod placement;
pub mod proppant_pack;
pub mod size_distribution;
pub mod system;
pub mod wall;

pub use contact::{Law, V3};
pub use error::{Error, Result};
pub use domain::Domain;
pub use material::Material;
pub use system::{Energy, Grains, Settings, System};
pub use wall::Wall;
