//! WGS84 lon/lat to UTM and back by the Krüger series to order n^6 (Karney 2011), sub-mm
//! inside a zone: the projection the devkit asks GeoPandas/PROJ for (`meta.projectedCoordSystem`,
//! e.g. `epsg:32611` = UTM 11N). All f64.

/// A UTM zone (1..=60) and hemisphere.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UtmZone {
    /// Zone number, 1..=60.
    pub zone: u8,
    /// Northern hemisphere (EPSG 326zz) or southern (EPSG 327zz, false northing 10 000 km).
    pub north: bool,
}

const A: f64 = 6_378_137.0;
const F: f64 = 1.0 / 298.257_223_563;
const K0: f64 = 0.9996;
const FALSE_EASTING: f64 = 500_000.0;
const FALSE_NORTHING_SOUTH: f64 = 10_000_000.0;

struct Series {
    e: f64,
    a_rect: f64,
    alpha: [f64; 6],
    beta: [f64; 6],
}

fn series() -> Series {
    let n = F / (2.0 - F);
    let (n2, n3) = (n * n, n * n * n);
    let (n4, n5, n6) = (n2 * n2, n2 * n3, n3 * n3);
    let alpha = [
        n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0 + 41.0 * n4 / 180.0 - 127.0 * n5 / 288.0
            + 7891.0 * n6 / 37800.0,
        13.0 * n2 / 48.0 - 3.0 * n3 / 5.0 + 557.0 * n4 / 1440.0 + 281.0 * n5 / 630.0
            - 1_983_433.0 * n6 / 1_935_360.0,
        61.0 * n3 / 240.0 - 103.0 * n4 / 140.0
            + 15061.0 * n5 / 26880.0
            + 167_603.0 * n6 / 181_440.0,
        49561.0 * n4 / 161_280.0 - 179.0 * n5 / 168.0 + 6_601_661.0 * n6 / 7_257_600.0,
        34729.0 * n5 / 80640.0 - 3_418_889.0 * n6 / 1_995_840.0,
        212_378_941.0 * n6 / 319_334_400.0,
    ];
    let beta = [
        n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0 - n4 / 360.0 - 81.0 * n5 / 512.0
            + 96199.0 * n6 / 604_800.0,
        n2 / 48.0 + n3 / 15.0 - 437.0 * n4 / 1440.0 + 46.0 * n5 / 105.0
            - 1_118_711.0 * n6 / 3_870_720.0,
        17.0 * n3 / 480.0 - 37.0 * n4 / 840.0 - 209.0 * n5 / 4480.0 + 5569.0 * n6 / 90720.0,
        4397.0 * n4 / 161_280.0 - 11.0 * n5 / 504.0 - 830_251.0 * n6 / 7_257_600.0,
        4583.0 * n5 / 161_280.0 - 108_847.0 * n6 / 3_991_680.0,
        20_648_693.0 * n6 / 638_668_800.0,
    ];
    Series {
        e: (F * (2.0 - F)).sqrt(),
        a_rect: A / (1.0 + n) * (1.0 + n2 / 4.0 + n4 / 64.0 + n6 / 256.0),
        alpha,
        beta,
    }
}

impl UtmZone {
    /// Parses a projected CRS name as nuPlan's `meta` table writes it: `epsg:32611`
    /// (case-insensitive, also `EPSG:32611` or a bare `32611`); `None` for anything that is
    /// not a WGS84 UTM zone (EPSG 32601..32660 north, 32701..32760 south).
    pub fn from_epsg_name(name: &str) -> Option<Self> {
        let t = name.trim();
        let code = t.rsplit(':').next().unwrap_or(t).trim();
        let c: u32 = code.parse().ok()?;
        let (north, zone) = match c {
            32601..=32660 => (true, c - 32600),
            32701..=32760 => (false, c - 32700),
            _ => return None,
        };
        Some(Self { zone: zone as u8, north })
    }

    fn central_meridian(&self) -> f64 {
        (6.0 * f64::from(self.zone) - 183.0).to_radians()
    }

    /// (lon, lat) in degrees to (easting, northing) in metres.
    pub fn forward(&self, lon_deg: f64, lat_deg: f64) -> (f64, f64) {
        let s = series();
        let phi = lat_deg.to_radians();
        let lam = lon_deg.to_radians() - self.central_meridian();
        let sphi = phi.sin();
        let tau_p = (sphi.atanh() - s.e * (s.e * sphi).atanh()).sinh();
        let xi_p = tau_p.atan2(lam.cos());
        let eta_p = (lam.sin() / (1.0 + tau_p * tau_p).sqrt()).atanh();
        let (mut xi, mut eta) = (xi_p, eta_p);
        for (j, a) in s.alpha.iter().enumerate() {
            let k = 2.0 * (j as f64 + 1.0);
            xi += a * (k * xi_p).sin() * (k * eta_p).cosh();
            eta += a * (k * xi_p).cos() * (k * eta_p).sinh();
        }
        let east = FALSE_EASTING + K0 * s.a_rect * eta;
        let north = K0 * s.a_rect * xi + if self.north { 0.0 } else { FALSE_NORTHING_SOUTH };
        (east, north)
    }

    /// (easting, northing) in metres to (lon, lat) in degrees.
    pub fn inverse(&self, east: f64, north: f64) -> (f64, f64) {
        let s = series();
        let n0 = if self.north { 0.0 } else { FALSE_NORTHING_SOUTH };
        let xi = (north - n0) / (K0 * s.a_rect);
        let eta = (east - FALSE_EASTING) / (K0 * s.a_rect);
        let (mut xi_p, mut eta_p) = (xi, eta);
        for (j, b) in s.beta.iter().enumerate() {
            let k = 2.0 * (j as f64 + 1.0);
            xi_p -= b * (k * xi).sin() * (k * eta).cosh();
            eta_p -= b * (k * xi).cos() * (k * eta).sinh();
        }
        let tau_p = xi_p.sin() / (eta_p.sinh().powi(2) + xi_p.cos().powi(2)).sqrt();
        let lam = eta_p.sinh().atan2(xi_p.cos());
        let e2 = s.e * s.e;
        let mut tau = tau_p / (1.0 - e2);
        for _ in 0..8 {
            let sigma = (s.e * (s.e * tau / (1.0 + tau * tau).sqrt()).atanh()).sinh();
            let tp = tau * (1.0 + sigma * sigma).sqrt() - sigma * (1.0 + tau * tau).sqrt();
            let d = (tau_p - tp) * (1.0 + (1.0 - e2) * tau * tau)
                / ((1.0 - e2) * (1.0 + tp * tp).sqrt() * (1.0 + tau * tau).sqrt());
            tau += d;
            if d.abs() < 1e-15 {
                break;
            }
        }
        ((lam + self.central_meridian()).to_degrees(), tau.atan().to_degrees())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The test vectors of `shared/reference/nuplan-format.md` §2.3 (Krüger series vs PROJ 9.5,
    /// < 1e-8 m; the first is GeographicLib's GeoConvert example).
    const VECTORS: [(f64, f64, u8, f64, f64); 6] = [
        (44.4, 33.3, 38, 444_140.544_9, 3_684_706.355_5),
        (-115.177_645_232_5, 36.121_838_060_8, 11, 664_000.0, 3_999_000.0),
        (-115.169_176_126_7, 36.125_905_872_3, 11, 664_753.74, 3_999_465.59),
        (-79.96, 40.42, 17, 588_228.587_3, 4_474_894.024),
        (103.787, 1.299, 48, 365_047.787_1, 143_611.165_1),
        (-71.05, 42.35, 19, 331_154.010_8, 4_690_672.815_3),
    ];

    #[test]
    fn forward_matches_proj_vectors() {
        for (lon, lat, zone, e, n) in VECTORS {
            let (x, y) = UtmZone { zone, north: true }.forward(lon, lat);
            // The vectors are printed to 0.1 mm (and 1e-10 deg, about 1e-5 m).
            assert!((x - e).abs() < 2e-4 && (y - n).abs() < 2e-4, "{lon},{lat}: {x},{y}");
        }
    }

    #[test]
    fn inverse_matches_proj_vectors() {
        for (lon, lat, zone, e, n) in VECTORS {
            let (lo, la) = UtmZone { zone, north: true }.inverse(e, n);
            assert!((lo - lon).abs() < 1e-8 && (la - lat).abs() < 1e-8, "{e},{n}: {lo},{la}");
        }
    }

    #[test]
    fn epsg_names() {
        assert_eq!(UtmZone::from_epsg_name("epsg:32611"), Some(UtmZone { zone: 11, north: true }));
        assert_eq!(UtmZone::from_epsg_name("EPSG:32748"), Some(UtmZone { zone: 48, north: false }));
        assert_eq!(UtmZone::from_epsg_name("32617"), Some(UtmZone { zone: 17, north: true }));
        assert_eq!(UtmZone::from_epsg_name("epsg:4326"), None);
        assert_eq!(UtmZone::from_epsg_name("epsg:32661"), None);
        assert_eq!(UtmZone::from_epsg_name("utm"), None);
    }

    proptest! {
        /// Inverse then forward returns the metric point to well under a millimetre anywhere
        /// within +-300 km of the central meridian, both hemispheres.
        #[test]
        fn round_trip_is_sub_millimetre(
            zone in 1u8..=60,
            north in any::<bool>(),
            de in -300_000.0f64..300_000.0,
            n in 0.0f64..8_500_000.0,
        ) {
            let z = UtmZone { zone, north };
            let northing = if north { n } else { 10_000_000.0 - n };
            let (lon, lat) = z.inverse(500_000.0 + de, northing);
            let (e2, n2) = z.forward(lon, lat);
            prop_assert!((e2 - 500_000.0 - de).abs() < 1e-6, "{}", e2 - 500_000.0 - de);
            prop_assert!((n2 - northing).abs() < 1e-6, "{}", n2 - northing);
        }
    }
}
