//! What the Rapier plant senses after a physics step: the contact impulse on
//! the end effector (the force sensor, with its drop-out count), the plate's
//! face, and the observation read from the multibody.

use super::convert::{to_na, to_vec};
use super::RapierPlant;
use crate::plant::PlantError;
use rapier3d_f64::math::Vector;

impl RapierPlant {
    /// Read the contact impulse of the physics step just taken, N·s: count
    /// a drop-out if it is one (see [`RapierPlant`]), remember it for the
    /// next step and for `contact`, and return it.
    pub(super) fn sense_contact(&mut self) -> Result<Vector, PlantError> {
        let imp = self.contact_impulse();
        if !imp.is_finite() {
            return Err(self.diverged("contact impulse is not finite".into()));
        }
        if imp == Vector::ZERO && self.last_impulse != Vector::ZERO {
            let overlap = self
                .plate
                .as_ref()
                .zip(self.plate_face())
                .is_some_and(|(pl, face)| match &self.tip_shape {
                    None => self.ee_point().dot(pl.normal) - face < self.ee_radius,
                    Some(shape) => {
                        let rb = &self.world.bodies[self.bodies[shape.body]];
                        let pose = super::convert::to_iso(rb.position()) * shape.origin;
                        let n = to_na(pl.normal);
                        shape.shape.support_point(&pose, &-n).coords.dot(&n) < face
                    }
                });
            self.dropouts += overlap as u64;
        }
        self.last_impulse = imp;
        Ok(imp)
    }

    /// Offset along the normal of the plate's face now, m (its x for the
    /// paper's wall); `None` with no surface.
    fn plate_face(&self) -> Option<f64> {
        self.plate.as_ref().map(|pl| {
            let c = self.world.bodies[pl.body].translation();
            pl.face_rest + (c - pl.centre_rest).dot(pl.normal)
        })
    }

    /// The end-effector point, world frame, m.
    pub(super) fn ee_point(&self) -> Vector {
        let rb = &self.world.bodies[self.bodies[self.model.ee.body]];
        rb.position().transform_point(to_vec(&self.model.ee.offset))
    }

    /// Impulse the contact solver applied to the end effector in the last
    /// physics step, N·s, world frame.
    fn contact_impulse(&self) -> Vector {
        let Some(pl) = &self.plate else {
            return Vector::ZERO;
        };
        match self
            .world
            .narrow_phase
            .contact_pair(self.ee_collider, pl.collider)
        {
            // `total_impulse` is the impulse on the pair's second collider.
            Some(pair) if pair.collider2 == self.ee_collider => pair.total_impulse(),
            Some(pair) => -pair.total_impulse(),
            None => Vector::ZERO,
        }
    }

    /// The bodies whose link shapes the contact solver pushed in the last
    /// physics step, as a bit mask (see
    /// [`Observation::link_contacts`](crate::plant::Observation::link_contacts)).
    fn link_contacts(&self) -> u64 {
        let Some(pl) = &self.plate else { return 0 };
        let np = &self.world.narrow_phase;
        self.link_colliders
            .iter()
            .filter(|(c, _)| {
                np.contact_pair(*c, pl.collider)
                    .is_some_and(|pair| pair.total_impulse() != Vector::ZERO)
            })
            .fold(0u64, |m, (_, b)| m | crate::plant::link_contact_bit(*b))
    }

    /// Refresh the observation from the multibody and the plate, with the
    /// period's average contact `force` (N) and `contact` flag.
    pub(super) fn update_observation(&mut self, force: Vector, contact: bool) {
        let mb = &self.world.multibody_joints[self.arm];
        let qd = mb.generalized_velocity();
        for (i, &l) in self.links.iter().enumerate() {
            let link = mb.link(l).expect("arm link");
            // The DoF is the joint frame's linear x coordinate for a slide,
            // its angular x coordinate for a revolute joint.
            let k = if self.model.joints[i].kind.slides() {
                0
            } else {
                3
            };
            self.obs.q[i] = link.joint().coords()[k];
            self.obs.qd[i] = qd[link.assembly_id()];
        }
        // End-effector velocity from the multibody's body Jacobian (computed
        // by Rapier at the final pose of the step) times its final
        // generalized velocity: in Rapier 0.36 `RigidBody::vels` of a
        // multibody link is not refreshed after the last solver substep, so
        // it lags `q̇`.
        let p = self.ee_point();
        let link = self.links[self.model.ee.body];
        let jac = mb.body_jacobian(link);
        let mut lin = Vector::ZERO;
        let mut ang = Vector::ZERO;
        for (j, &w) in qd.iter().enumerate() {
            lin += Vector::new(jac[(0, j)], jac[(1, j)], jac[(2, j)]) * w;
            ang += Vector::new(jac[(3, j)], jac[(4, j)], jac[(5, j)]) * w;
        }
        let rb = &self.world.bodies[self.bodies[self.model.ee.body]];
        let com = rb.position().transform_point(rb.local_center_of_mass());
        self.obs.t = self.steps as f64 * self.cfg.control_period;
        self.obs.ee_position = to_na(p);
        self.obs.ee_velocity = to_na(lin + ang.cross(p - com));
        self.obs.force = to_na(force);
        self.obs.contact = contact;
        self.obs.link_contacts = self.cfg.link_collisions.then(|| self.link_contacts());
        self.obs.surface_x = match self.plate_face() {
            Some(face) => face + self.ee_radius,
            None => f64::INFINITY,
        };
    }
}
