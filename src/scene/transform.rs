//! Object transforms in document order and rigid motion keys (translation lerp, rotation
//! slerp; format page "Transforms" and "Motion").

use glam::{Affine3A, Mat3, Quat, Vec3};

/// One transform element. Rotations are right-handed, in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Transform {
    Translate(Vec3),
    RotateX(f32),
    RotateY(f32),
    RotateZ(f32),
    Scale(f32),
}

impl Transform {
    pub fn to_affine(self) -> Affine3A {
        match self {
            Transform::Translate(v) => Affine3A::from_translation(v),
            Transform::RotateX(a) => Affine3A::from_rotation_x(a.to_radians()),
            Transform::RotateY(a) => Affine3A::from_rotation_y(a.to_radians()),
            Transform::RotateZ(a) => Affine3A::from_rotation_z(a.to_radians()),
            Transform::Scale(s) => Affine3A::from_scale(Vec3::splat(s)),
        }
    }

    /// Uniform scale factor this transform applies to lengths.
    pub fn scale_factor(self) -> f32 {
        match self {
            Transform::Scale(s) => s,
            _ => 1.0,
        }
    }
}

/// `world_from_object` of a list: the first transform listed acts on the object first.
pub fn compose(list: &[Transform]) -> Affine3A {
    list.iter()
        .fold(Affine3A::IDENTITY, |acc, t| t.to_affine() * acc)
}

/// Product of the uniform scale factors of a list.
pub fn scale_of(list: &[Transform]) -> f32 {
    list.iter().map(|t| t.scale_factor()).product()
}

/// A rigid transform x ↦ R·x + T.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    pub rotation: Quat,
    pub translation: Vec3,
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid {
        rotation: Quat::IDENTITY,
        translation: Vec3::ZERO,
    };

    /// The rigid transform of a list of Translate/Rotate elements (Scale is refused by the parser).
    pub fn from_list(list: &[Transform]) -> Rigid {
        let a = compose(list);
        let rotation = Quat::from_mat3(&Mat3::from(a.matrix3)).normalize();
        Rigid {
            rotation,
            translation: Vec3::from(a.translation),
        }
    }

    pub fn to_affine(self) -> Affine3A {
        Affine3A::from_rotation_translation(self.rotation, self.translation)
    }

    /// Linear translation, spherical rotation (shortest arc).
    pub fn interpolate(a: &Rigid, b: &Rigid, s: f32) -> Rigid {
        Rigid {
            rotation: a.rotation.slerp(b.rotation, s).normalize(),
            translation: a.translation.lerp(b.translation, s),
        }
    }
}

/// Motion keys baked as rigid transforms with their times.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionPath {
    pub times: Vec<f32>,
    pub keys: Vec<Rigid>,
}

impl MotionPath {
    /// The key transform at time `t`; before the first key and after the last the end key holds.
    pub fn at(&self, t: f32) -> Rigid {
        let n = self.times.len();
        if n == 0 {
            return Rigid::IDENTITY;
        }
        if !(t > self.times[0]) {
            return self.keys[0];
        }
        if t >= self.times[n - 1] {
            return self.keys[n - 1];
        }
        let i = self.times.partition_point(|&k| k <= t) - 1;
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        Rigid::interpolate(&self.keys[i], &self.keys[i + 1], s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_listed_acts_first() {
        // Translate then rotate: the translated point is rotated about the origin.
        let m = compose(&[
            Transform::Translate(Vec3::new(1.0, 0.0, 0.0)),
            Transform::RotateZ(90.0),
        ]);
        let p = m.transform_point3(Vec3::ZERO);
        assert!((p - Vec3::new(0.0, 1.0, 0.0)).length() < 1e-6);
        // Rotate then translate: rotation of the origin does nothing.
        let m = compose(&[
            Transform::RotateZ(90.0),
            Transform::Translate(Vec3::new(1.0, 0.0, 0.0)),
        ]);
        let p = m.transform_point3(Vec3::ZERO);
        assert!((p - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn rotations_are_right_handed() {
        let x = compose(&[Transform::RotateX(90.0)]).transform_vector3(Vec3::Y);
        assert!((x - Vec3::Z).length() < 1e-6);
        let y = compose(&[Transform::RotateY(90.0)]).transform_vector3(Vec3::Z);
        assert!((y - Vec3::X).length() < 1e-6);
        let z = compose(&[Transform::RotateZ(90.0)]).transform_vector3(Vec3::X);
        assert!((z - Vec3::Y).length() < 1e-6);
    }

    #[test]
    fn scale_is_uniform_and_composes() {
        let l = [Transform::Scale(2.0), Transform::Scale(3.0)];
        assert_eq!(scale_of(&l), 6.0);
        let p = compose(&l).transform_point3(Vec3::ONE);
        assert!((p - Vec3::splat(6.0)).length() < 1e-5);
    }

    #[test]
    fn motion_holds_end_keys_and_interpolates_between() {
        let path = MotionPath {
            times: vec![0.0, 0.4, 1.0],
            keys: vec![
                Rigid::from_list(&[Transform::Translate(Vec3::ZERO)]),
                Rigid::from_list(&[Transform::Translate(Vec3::new(20.0, 0.0, 0.0))]),
                Rigid::from_list(&[
                    Transform::Translate(Vec3::new(26.0, 0.0, 9.0)),
                    Transform::RotateY(40.0),
                ]),
            ],
        };
        assert_eq!(path.at(-1.0).translation, Vec3::ZERO);
        assert!((path.at(0.2).translation - Vec3::new(10.0, 0.0, 0.0)).length() < 1e-5);
        let end = path.at(5.0);
        assert_eq!(end, path.keys[2]);
        // Halfway between keys 1 and 2 the rotation is half of 40° about Y.
        let mid = path.at(0.7);
        let (axis, angle) = mid.rotation.to_axis_angle();
        assert!((angle.to_degrees() - 20.0).abs() < 1e-3);
        assert!((axis - Vec3::Y).length() < 1e-4);
    }
}
