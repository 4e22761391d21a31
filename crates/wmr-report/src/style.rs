//! Colours and labels shared by the figures and the HTML playback.
//!
//! Every controller that ships with wmr has a fixed colour, and the first controller of any
//! other kind gets the first colour of [`EXTRA`]: eleven controllers and the reference in all. The
//! seed's three keep their Okabe–Ito colours; the next seven were chosen (from the Okabe–Ito,
//! Tol and ColorBrewer sets) to maximise the smallest CIEDE2000 difference between any two of
//! the eleven lines of that time — for normal vision and for simulated protanopia, deuteranopia and
//! tritanopia (Machado, Oliveira & Fernandes 2009, severity 1) — among colours that stand out
//! from the white background (ΔE₀₀ ≥ 25 in every vision) and from the black axes and text
//! (lightness L* > 22). The smallest pairwise difference is 9.9 (the MPC's light green against
//! the sky blue of the first other kind, under tritanopia); a test checks the bounds (ΔE₀₀ ≥ 9.5
//! between lines, ≥ 25 against white). Further controllers take the rest of [`EXTRA`]
//! in order of first appearance (cycling), without that guarantee. The reference is also drawn
//! dashed. `nn_gain_tuning`'s dark aubergine came later, from a search of the 16-level RGB grid
//! for the colour farthest from those eleven under the same constraints (ΔE₀₀ ≥ 15.8 from each).
//!
//! | key | legend label | colour |
//! |---|---|---|
//! | `kinematic_pd` | kinematic + PD | bluish green `#009E73` |
//! | `computed_torque` | backstepping CT | vermillion `#D55E00` |
//! | `nn` | NN inverse model | blue `#0072B2` |
//! | `computed_torque_pi` | CT + integral | dark brown `#661100` |
//! | `adaptive_computed_torque` | adaptive CT | dark red `#B2182B` |
//! | `dynamic_feedback_linearization` | dynamic FL | dark blue `#004488` |
//! | `sliding_mode` | sliding mode | reddish purple `#CC79A7` |
//! | `ramsete` | RAMSETE | orange `#E69F00` |
//! | `mpc` | MPC | light green `#7FBF7B` |
//! | `nn_gain_tuning` | NN gain tuning | dark aubergine `#443344` |
//! | first other kind | its name | sky blue `#56B4E9` |
//! | reference | reference | grey `#666666`, dashed |
//!
//! The population study adds baselines and ablations as rows of its own ([`VARIANTS`]): the
//! identified-model computed torque in a light brown, and the NN's variants in blues and
//! violets, related to the NN's blue. They are not in the set above. Chosen by the same greedy
//! search restricted to those hues, they keep ΔE₀₀ ≥ 7.9 against every other line of the
//! eighteen (the twelve above and each other) in all four visions, and ≥ 25 against white; a
//! test checks ΔE₀₀ ≥ 7.5 and ≥ 25. That is less than the 9.5 of the tested set: when they
//! share a figure with the others, tell them apart by the legend order and labels too. The NN
//! with its gains tuned online came later: its light green is the colour of the 16-level RGB grid
//! farthest from all the lines before it (ΔE₀₀ ≥ 11.5 in the four visions).
//!
//! | key | legend label | colour |
//! |---|---|---|
//! | `computed_torque_identified` | CT (identified model) | light brown `#AA7755` |
//! | `nn_untrained` | NN untrained | periwinkle `#8877FF` |
//! | `nn_other_robot` | NN trained on nominal robot | muted purple `#775588` |
//! | `nn_offline_only` | NN offline only | pure blue `#0000EE` |
//! | `nn_no_robust` | NN no robust term | violet `#9922FF` |
//! | `nn_no_emod` | NN no e-mod | indigo `#3300AA` |
//! | `nn_gain_tuned` | NN, gains tuned online | light green `#77FF66` |

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// `#rrggbb`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// A controller with a fixed colour and legend label.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KnownController {
    /// The controller name as the simulator spells it.
    pub key: &'static str,
    /// What legends and the playback show.
    pub label: &'static str,
    /// Its colour everywhere.
    pub colour: Rgb,
}

/// The controllers that ship with wmr: the seed study's (kinematic law + PD, backstepping
/// computed torque, NN inverse model), then the library's trackers.
pub const KNOWN: [KnownController; 10] = [
    KnownController { key: "kinematic_pd", label: "kinematic + PD", colour: Rgb(0x00, 0x9e, 0x73) },
    KnownController { key: "computed_torque", label: "backstepping CT", colour: Rgb(0xd5, 0x5e, 0x00) },
    KnownController { key: "nn", label: "NN inverse model", colour: Rgb(0x00, 0x72, 0xb2) },
    KnownController { key: "computed_torque_pi", label: "CT + integral", colour: Rgb(0x66, 0x11, 0x00) },
    KnownController { key: "adaptive_computed_torque", label: "adaptive CT", colour: Rgb(0xb2, 0x18, 0x2b) },
    KnownController { key: "dynamic_feedback_linearization", label: "dynamic FL", colour: Rgb(0x00, 0x44, 0x88) },
    KnownController { key: "sliding_mode", label: "sliding mode", colour: Rgb(0xcc, 0x79, 0xa7) },
    KnownController { key: "ramsete", label: "RAMSETE", colour: Rgb(0xe6, 0x9f, 0x00) },
    KnownController { key: "mpc", label: "MPC", colour: Rgb(0x7f, 0xbf, 0x7b) },
    KnownController { key: "nn_gain_tuning", label: "NN gain tuning", colour: Rgb(0x44, 0x33, 0x44) },
];

/// The population study's baselines and NN ablations: fixed labels and colours outside the
/// colour-blind-tested set of [`KNOWN`] (module docs).
pub const VARIANTS: [KnownController; 7] = [
    KnownController { key: "computed_torque_identified", label: "CT (identified model)", colour: Rgb(0xaa, 0x77, 0x55) },
    KnownController { key: "nn_untrained", label: "NN untrained", colour: Rgb(0x88, 0x77, 0xff) },
    KnownController { key: "nn_other_robot", label: "NN trained on nominal robot", colour: Rgb(0x77, 0x55, 0x88) },
    KnownController { key: "nn_offline_only", label: "NN offline only", colour: Rgb(0x00, 0x00, 0xee) },
    KnownController { key: "nn_no_robust", label: "NN no robust term", colour: Rgb(0x99, 0x22, 0xff) },
    KnownController { key: "nn_no_emod", label: "NN no e-mod", colour: Rgb(0x33, 0x00, 0xaa) },
    KnownController { key: "nn_gain_tuned", label: "NN, gains tuned online", colour: Rgb(0x77, 0xff, 0x66) },
];

/// Colours for other controller names, handed out in order; only the first is part of the
/// tested colour-blind-safe set (module docs).
pub const EXTRA: [Rgb; 6] = [
    Rgb(0x56, 0xb4, 0xe9), // sky blue
    Rgb(0x8c, 0x56, 0x4b), // brown
    Rgb(0x7f, 0x3c, 0x8d), // purple
    Rgb(0xb8, 0x9b, 0x00), // dark yellow
    Rgb(0x99, 0x99, 0x33), // olive
    Rgb(0xee, 0x99, 0xaa), // pink
];

/// The reference trajectory's colour (drawn dashed).
pub const REFERENCE: Rgb = Rgb(0x66, 0x66, 0x66);

fn known(name: &str) -> Option<&'static KnownController> {
    KNOWN.iter().chain(VARIANTS.iter()).find(|k| k.key == name)
}

/// The legend label of a controller: the fixed label of a key of [`KNOWN`] or [`VARIANTS`],
/// else the name itself.
pub fn label(controller: &str) -> &str {
    known(controller).map_or(controller, |k| k.label)
}

/// The colour of each controller of a series list, in the same order: fixed for the keys of
/// [`KNOWN`] and [`VARIANTS`], [`EXTRA`] in order of first appearance for the others (a repeated name keeps its
/// colour).
pub fn colours<'n>(controllers: impl IntoIterator<Item = &'n str>) -> Vec<Rgb> {
    let mut unknown: Vec<&str> = Vec::new();
    controllers
        .into_iter()
        .map(|name| match known(name) {
            Some(k) => k.colour,
            None => {
                let i = unknown.iter().position(|u| *u == name).unwrap_or_else(|| {
                    unknown.push(name);
                    unknown.len() - 1
                });
                EXTRA[i % EXTRA.len()]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_controllers_keep_their_colour_whatever_the_order() {
        let a = colours(["nn", "x", "computed_torque", "kinematic_pd"]);
        let b = colours(["kinematic_pd", "computed_torque", "nn"]);
        assert_eq!(a[0], b[2]);
        assert_eq!(a[2], b[1]);
        assert_eq!(a[3], b[0]);
        assert_eq!(a[1], EXTRA[0]);
    }

    #[test]
    fn unknown_controllers_get_distinct_colours_in_order() {
        let c = colours(["a", "b", "a", "c"]);
        assert_eq!(c, vec![EXTRA[0], EXTRA[1], EXTRA[0], EXTRA[2]]);
        let all: Vec<Rgb> = KNOWN.iter().chain(&VARIANTS).map(|k| k.colour).chain([REFERENCE]).collect();
        assert!(EXTRA.iter().all(|e| !all.contains(e)));
        let mut keys: Vec<&str> = KNOWN.iter().chain(&VARIANTS).map(|k| k.key).collect();
        keys.dedup();
        assert_eq!(keys.len(), 17, "a key is listed twice");
    }

    // Machado, Oliveira & Fernandes (2009), severity 1.0, linear RGB.
    const PROTAN: [[f64; 3]; 3] = [[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216], [-0.003882, -0.048116, 1.051998]];
    const DEUTAN: [[f64; 3]; 3] = [[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413], [-0.011820, 0.042940, 0.968881]];
    const TRITAN: [[f64; 3]; 3] = [[1.255528, -0.076749, -0.178779], [-0.078411, 0.930809, 0.147602], [0.004733, 0.691367, 0.303900]];

    /// sRGB → CIELAB (D65) of the colour as seen with `vision`: `None` for normal vision, else
    /// a Machado et al. (2009) severity-1 simulation matrix applied in linear RGB.
    fn lab(c: Rgb, vision: Option<&[[f64; 3]; 3]>) -> [f64; 3] {
        let lin = |u: u8| {
            let c = u as f64 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        };
        let mut l = [lin(c.0), lin(c.1), lin(c.2)];
        if let Some(m) = vision {
            l = [0, 1, 2].map(|i| (m[i][0] * l[0] + m[i][1] * l[1] + m[i][2] * l[2]).clamp(0.0, 1.0));
        }
        let xyz = [
            (0.4124 * l[0] + 0.3576 * l[1] + 0.1805 * l[2]) / 0.95047,
            0.2126 * l[0] + 0.7152 * l[1] + 0.0722 * l[2],
            (0.0193 * l[0] + 0.1192 * l[1] + 0.9505 * l[2]) / 1.08883,
        ];
        let f = |t: f64| if t > 216.0 / 24389.0 { t.cbrt() } else { (24389.0 / 27.0 * t + 16.0) / 116.0 };
        let [fx, fy, fz] = xyz.map(f);
        [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
    }

    /// CIEDE2000 colour difference (Sharma, Wu & Dalal 2005).
    fn de2000(p: [f64; 3], q: [f64; 3]) -> f64 {
        let (c1, c2) = (p[1].hypot(p[2]), q[1].hypot(q[2]));
        let cb7 = ((c1 + c2) / 2.0).powi(7);
        let g = 0.5 * (1.0 - (cb7 / (cb7 + 25f64.powi(7))).sqrt());
        let (a1, a2) = ((1.0 + g) * p[1], (1.0 + g) * q[1]);
        let (c1, c2) = (a1.hypot(p[2]), a2.hypot(q[2]));
        let hue = |b: f64, a: f64| b.atan2(a).to_degrees().rem_euclid(360.0);
        let (h1, h2) = (hue(p[2], a1), hue(q[2], a2));
        let mut dh = h2 - h1;
        if c1 * c2 == 0.0 {
            dh = 0.0;
        } else if dh > 180.0 {
            dh -= 360.0;
        } else if dh < -180.0 {
            dh += 360.0;
        }
        let dhh = 2.0 * (c1 * c2).sqrt() * (dh / 2.0).to_radians().sin();
        let (lb, cb) = ((p[0] + q[0]) / 2.0, (c1 + c2) / 2.0);
        let hb = if c1 * c2 == 0.0 {
            h1 + h2
        } else if (h1 - h2).abs() <= 180.0 {
            (h1 + h2) / 2.0
        } else if h1 + h2 < 360.0 {
            (h1 + h2 + 360.0) / 2.0
        } else {
            (h1 + h2 - 360.0) / 2.0
        };
        let cos = |d: f64| d.to_radians().cos();
        let t = 1.0 - 0.17 * cos(hb - 30.0) + 0.24 * cos(2.0 * hb) + 0.32 * cos(3.0 * hb + 6.0) - 0.20 * cos(4.0 * hb - 63.0);
        let dtheta = 30.0 * (-((hb - 275.0) / 25.0).powi(2)).exp();
        let rc = 2.0 * (cb.powi(7) / (cb.powi(7) + 25f64.powi(7))).sqrt();
        let sl = 1.0 + 0.015 * (lb - 50.0).powi(2) / (20.0 + (lb - 50.0).powi(2)).sqrt();
        let (sc, sh) = (1.0 + 0.045 * cb, 1.0 + 0.015 * cb * t);
        let rt = -(2.0 * dtheta).to_radians().sin() * rc;
        let (x, y, z) = ((q[0] - p[0]) / sl, (c2 - c1) / sc, dhh / sh);
        (x * x + y * y + z * z + rt * y * z).sqrt()
    }

    /// Eleven controllers and the reference stay apart for normal vision and the three
    /// dichromacies, and every line stands out from the white background.
    #[test]
    fn ten_controllers_are_distinguishable_for_colour_blind_readers() {
        // The CIEDE2000 implementation against Sharma et al.'s published test pair 1.
        assert!((de2000([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485]) - 2.0425).abs() < 1e-4);
        let mut names: Vec<&str> = KNOWN.iter().map(|k| k.key).collect();
        names.push("my_kind");
        let mut lines = colours(names.iter().copied());
        assert_eq!(lines.len(), 11);
        lines.push(REFERENCE);
        for vision in [None, Some(&PROTAN), Some(&DEUTAN), Some(&TRITAN)] {
            let white = lab(Rgb(255, 255, 255), vision);
            for (i, a) in lines.iter().enumerate() {
                let la = lab(*a, vision);
                assert!(de2000(la, white) >= 25.0, "{} is too pale ({vision:?})", a.hex());
                for b in &lines[i + 1..] {
                    let d = de2000(la, lab(*b, vision));
                    assert!(d >= 9.5, "{} and {} differ by only {d:.1} ({vision:?})", a.hex(), b.hex());
                }
            }
        }
    }

    /// The study's variants stay apart from every other fixed line and from each other (by
    /// less than the tested set: ΔE₀₀ ≥ 7.5, module docs), and from white.
    #[test]
    fn variants_are_distinguishable_by_a_smaller_margin() {
        let lines: Vec<Rgb> = KNOWN.iter().map(|k| k.colour).chain([EXTRA[0], REFERENCE]).collect();
        let mut min = f64::INFINITY;
        for vision in [None, Some(&PROTAN), Some(&DEUTAN), Some(&TRITAN)] {
            let white = lab(Rgb(255, 255, 255), vision);
            for (i, v) in VARIANTS.iter().enumerate() {
                let lv = lab(v.colour, vision);
                assert!(de2000(lv, white) >= 25.0, "{} is too pale ({vision:?})", v.key);
                for o in lines.iter().chain(VARIANTS[i + 1..].iter().map(|k| &k.colour)) {
                    let d = de2000(lv, lab(*o, vision));
                    min = min.min(d);
                    assert!(d >= 7.5, "{} and {} differ by only {d:.1} ({vision:?})", v.key, o.hex());
                }
            }
        }
        assert!(min < 8.5, "the documented smallest difference (7.9) is out of date: {min:.1}");
    }

    #[test]
    fn labels_and_hex() {
        assert_eq!(label("nn"), "NN inverse model");
        assert_eq!(label("mine"), "mine");
        assert_eq!(label("nn_no_emod"), "NN no e-mod");
        assert_eq!(colours(["nn_untrained"]), vec![VARIANTS[1].colour]);
        assert_eq!(Rgb(0, 0x72, 0xb2).hex(), "#0072b2");
    }
}
