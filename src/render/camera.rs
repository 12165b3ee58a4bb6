//! The pinhole / thin-lens camera of the format page ("Camera", "DepthOfField").

use crate::geometry::Ray;
use crate::scene::RenderSettings;
use glam::Vec3;

#[derive(Clone, Debug)]
pub struct Camera {
    pub position: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub width: u32,
    pub height: u32,
    tan_half: f32,
    /// Thin lens: radius R = focal / (2N) and the focus distance (0 radius = pinhole).
    pub lens_radius: f32,
    pub focus_distance: f32,
}

impl Camera {
    pub fn new(s: &RenderSettings) -> Camera {
        let c = &s.camera;
        let forward = (c.look_at - c.position).normalize();
        let right = forward.cross(c.up).normalize();
        let up = right.cross(forward);
        let (lens_radius, focus_distance) = match &s.depth_of_field {
            Some(d) => (c.focal_length() / (2.0 * d.fnumber), d.distance),
            None => (0.0, 1.0),
        };
        Camera {
            position: c.position,
            forward,
            right,
            up,
            width: s.width,
            height: s.height,
            tan_half: (c.fov.to_radians() * 0.5).tan(),
            lens_radius,
            focus_distance,
        }
    }

    /// Direction through film point (x, y) in pixel units (x right, y down; the centre of
    /// pixel (i, j) is (i + ½, j + ½)), not normalised; its forward component is 1.
    #[inline]
    pub fn direction(&self, x: f32, y: f32) -> Vec3 {
        let w = self.width as f32;
        let h = self.height as f32;
        let sx = (2.0 * x / w - 1.0) * self.tan_half;
        let sy = (1.0 - 2.0 * y / h) * self.tan_half * h / w;
        self.forward + self.right * sx + self.up * sy
    }

    /// Primary ray through film point (x, y) from lens point `lens` on the unit disc.
    #[inline]
    pub fn ray(&self, x: f32, y: f32, lens: [f32; 2], time: f32) -> Ray {
        let d = self.direction(x, y);
        if self.lens_radius <= 0.0 {
            return Ray::new(self.position, d.normalize(), time);
        }
        // The plane of sharp focus is perpendicular to the view at `focus_distance`; d has
        // unit forward component, so the focus point is position + d·distance.
        let focus = self.position + d * self.focus_distance;
        let origin = self.position + (self.right * lens[0] + self.up * lens[1]) * self.lens_radius;
        Ray::new(origin, (focus - origin).normalize(), time)
    }
}
