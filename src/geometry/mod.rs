//! Primitives the renderer intersects: triangles, spheres, boxes and capped
//! cylinders, with their normals, areas and uniform area sampling.

pub mod cuboid;
pub mod cylinder;
pub mod sphere;
pub mod triangle;

use glam::Vec3;

pub use cylinder::Cylinder;
pub use triangle::RayPre;

/// A primitive in world space, compact enough to sit in the BVH's order.
#[derive(Clone, Copy, Debug)]
pub enum Prim {
    /// a triangle (vertices counter-clockwise from outside)
    Triangle([Vec3; 3]),
    /// a sphere
    Sphere {
        /// centre
        center: Vec3,
        /// radius
        radius: f32,
    },
    /// an axis-aligned box
    Cuboid {
        /// lowest corner
        min: Vec3,
        /// highest corner
        max: Vec3,
    },
    /// a capped cylinder, stored beside the primitives (it is the largest shape)
    Cylinder(u32),
}

/// What an intersection needs to finish the hit record later.
#[derive(Clone, Copy, Debug, Default)]
pub struct PrimHit {
    /// distance along the ray
    pub t: f32,
    /// barycentrics of vertices 1 and 2 for triangles
    pub uv: (f32, f32),
}

/// A point on a surface with its outward normal.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// position
    pub p: Vec3,
    /// outward unit normal
    pub n: Vec3,
}

/// Distance to move a spawned ray off a surface at `p`, so it does not hit
/// the surface it left. It grows with `|p|` (float error of a hit point is
/// relative to its magnitude) plus a floor relative to the scene's size, so a
/// scene scaled by any factor gets the same relative offsets.
#[inline]
pub fn offset_at(p: Vec3, scene_extent: f32) -> f32 {
    1e-5 * p.abs().max_element() + 1e-6 * scene_extent
}

impl Prim {
    /// Closest intersection with `t` in `(0, tmax)`, or `None`.
    #[inline(always)]
    pub fn intersect(&self, pre: &RayPre, tmax: f32, cylinders: &[Cylinder]) -> Option<PrimHit> {
        // Triangles first, with one test of the tag: meshes make most
        // primitives, and a jump table over all four shapes cost each test
        // an indirect jump.
        if let Prim::Triangle(v) = self {
            return triangle::intersect(v, pre, tmax);
        }
        match self {
            Prim::Triangle(v) => triangle::intersect(v, pre, tmax),
            Prim::Sphere { center, radius } => {
                sphere::intersect(*center, *radius, pre.o, pre.d, tmax)
                    .map(|t| PrimHit { t, uv: (0.0, 0.0) })
            }
            Prim::Cuboid { min, max } => cuboid::intersect(*min, *max, pre.o, pre.inv_d, tmax)
                .map(|t| PrimHit { t, uv: (0.0, 0.0) }),
            Prim::Cylinder(i) => cylinders[*i as usize]
                .intersect(pre.o, pre.d, tmax)
                .map(|t| PrimHit { t, uv: (0.0, 0.0) }),
        }
    }

    /// The outward geometric normal at `p` (a point on the surface).
    #[inline]
    pub fn normal(&self, p: Vec3, cylinders: &[Cylinder]) -> Vec3 {
        match self {
            Prim::Triangle(v) => (v[1] - v[0]).cross(v[2] - v[0]).normalize(),
            Prim::Sphere { center, .. } => (p - *center).normalize(),
            Prim::Cuboid { min, max } => cuboid::normal(*min, *max, p),
            Prim::Cylinder(i) => cylinders[*i as usize].normal(p),
        }
    }

    /// Surface area.
    pub fn area(&self, cylinders: &[Cylinder]) -> f32 {
        match self {
            Prim::Triangle(v) => 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length(),
            Prim::Sphere { radius, .. } => 4.0 * std::f32::consts::PI * radius * radius,
            Prim::Cuboid { min, max } => {
                let e = *max - *min;
                2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
            }
            Prim::Cylinder(i) => cylinders[*i as usize].area(),
        }
    }

    /// A point uniformly distributed over the surface area.
    pub fn sample_area(&self, u: [f32; 3], cylinders: &[Cylinder]) -> SurfacePoint {
        match self {
            Prim::Triangle(v) => triangle::sample(v, u[0], u[1]),
            Prim::Sphere { center, radius } => {
                let n = sphere::uniform_direction(u[0], u[1]);
                SurfacePoint {
                    p: *center + n * *radius,
                    n,
                }
            }
            Prim::Cuboid { min, max } => cuboid::sample(*min, *max, u),
            Prim::Cylinder(i) => cylinders[*i as usize].sample(u),
        }
    }

    /// Axis-aligned bounds.
    pub fn bounds(&self, cylinders: &[Cylinder]) -> (Vec3, Vec3) {
        match self {
            Prim::Triangle(v) => (v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2])),
            Prim::Sphere { center, radius } => (*center - *radius, *center + *radius),
            Prim::Cuboid { min, max } => (*min, *max),
            Prim::Cylinder(i) => cylinders[*i as usize].bounds(),
        }
    }
}
