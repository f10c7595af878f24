//! The area frame and MAVLink's local NED frame, and a move as a velocity setpoint.

use onboard::moves::{speed, DIRECTIONS};

/// The area point (x east, y north) of a local NED position (north, east): the NED origin is the
/// area's south-west corner.
pub fn area_from_ned(north: f32, east: f32) -> (f32, f32) {
    (east, north)
}

/// The NED velocity (north, east), m/s, of trajectory action `mv` at `v_max` (hover and an
/// out-of-range index: zero), the move's direction in the area frame turned into NED.
pub fn ned_velocity(mv: usize, v_max: f32) -> (f32, f32) {
    let d = DIRECTIONS.get(mv).copied().unwrap_or([0.0, 0.0]);
    let s = speed(mv, v_max);
    (d[1] * s, d[0] * s)
}

/// The origin of `GLOBAL_POSITION_INT` positions: the area's south-west corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Origin {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
}

/// Mean Earth radius, m (the equirectangular projection's; within 0.5 % of the local radius
/// everywhere, so within 5 m over a 1 km area).
const EARTH_RADIUS_M: f64 = 6_371_000.0;

impl Origin {
    /// The local NED (north, east) of a position in 1e-7 degrees, by the equirectangular
    /// projection around the origin (adequate over a mission area of a few km).
    pub fn ned(&self, lat_e7: i32, lon_e7: i32) -> (f32, f32) {
        let (lat, lon) = (f64::from(lat_e7) * 1e-7, f64::from(lon_e7) * 1e-7);
        let north = (lat - self.lat_deg).to_radians() * EARTH_RADIUS_M;
        let east =
            (lon - self.lon_deg).to_radians() * EARTH_RADIUS_M * self.lat_deg.to_radians().cos();
        (north as f32, east as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_turn_into_ned_velocities() {
        // Index 1 flies +x (east), 3 +y (north), 0 hovers; out of range hovers.
        assert_eq!(ned_velocity(1, 20.0), (0.0, 20.0));
        assert_eq!(ned_velocity(3, 20.0), (20.0, 0.0));
        assert_eq!(ned_velocity(0, 20.0), (0.0, 0.0));
        assert_eq!(ned_velocity(99, 20.0), (0.0, 0.0));
        let (n, e) = ned_velocity(2, 20.0);
        assert!((n - 20.0 * core::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6 && n == e);
        assert_eq!(area_from_ned(3.0, 4.0), (4.0, 3.0));
    }

    #[test]
    fn a_global_position_is_local_metres_from_the_origin() {
        let o = Origin {
            lat_deg: 47.0,
            lon_deg: 8.0,
        };
        assert_eq!(o.ned(470_000_000, 80_000_000), (0.0, 0.0));
        // 0.001° of latitude is 111.19 m; of longitude at 47° 111.19 · cos 47° = 75.83 m.
        let (n, e) = o.ned(470_010_000, 80_010_000);
        assert!((n - 111.195).abs() < 0.01, "{n}");
        assert!((e - 75.836).abs() < 0.01, "{e}");
    }
}
