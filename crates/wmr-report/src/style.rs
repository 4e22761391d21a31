//! Colours and labels shared by the figures and the HTML playback.
//!
//! The three controllers of the study have fixed colours (Okabe–Ito, readable by colour-blind
//! readers); any other controller name gets the next colour of [`EXTRA`] in order of first
//! appearance in the series list (cycling if there are more than eight). The reference is a
//! dashed grey line.
//!
//! | key | legend label | colour |
//! |---|---|---|
//! | `kinematic_pd` | kinematic + PD | bluish green `#009E73` |
//! | `computed_torque` | backstepping CT | vermillion `#D55E00` |
//! | `nn` | NN inverse model | blue `#0072B2` |
//! | reference | reference | grey `#666666`, dashed |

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

/// The study's controllers (kinematic law + PD, backstepping computed torque, NN inverse model).
pub const KNOWN: [KnownController; 3] = [
    KnownController { key: "kinematic_pd", label: "kinematic + PD", colour: Rgb(0x00, 0x9e, 0x73) },
    KnownController { key: "computed_torque", label: "backstepping CT", colour: Rgb(0xd5, 0x5e, 0x00) },
    KnownController { key: "nn", label: "NN inverse model", colour: Rgb(0x00, 0x72, 0xb2) },
];

/// Colours for other controller names, handed out in order.
pub const EXTRA: [Rgb; 8] = [
    Rgb(0xe6, 0x9f, 0x00), // orange
    Rgb(0xcc, 0x79, 0xa7), // reddish purple
    Rgb(0x56, 0xb4, 0xe9), // sky blue
    Rgb(0x8c, 0x56, 0x4b), // brown
    Rgb(0x7f, 0x3c, 0x8d), // purple
    Rgb(0xb8, 0x9b, 0x00), // dark yellow
    Rgb(0x1b, 0x1b, 0x1b), // near black
    Rgb(0x99, 0x99, 0x33), // olive
];

/// The reference trajectory's colour (drawn dashed).
pub const REFERENCE: Rgb = Rgb(0x66, 0x66, 0x66);

fn known(name: &str) -> Option<&'static KnownController> {
    KNOWN.iter().find(|k| k.key == name)
}

/// The legend label of a controller: the fixed label of a known key, else the name itself.
pub fn label(controller: &str) -> &str {
    known(controller).map_or(controller, |k| k.label)
}

/// The colour of each controller of a series list, in the same order: fixed for the known
/// keys, [`EXTRA`] in order of first appearance for the others (a repeated name keeps its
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
        let all = [KNOWN[0].colour, KNOWN[1].colour, KNOWN[2].colour, REFERENCE];
        assert!(EXTRA.iter().all(|e| !all.contains(e)));
    }

    #[test]
    fn labels_and_hex() {
        assert_eq!(label("nn"), "NN inverse model");
        assert_eq!(label("mine"), "mine");
        assert_eq!(Rgb(0, 0x72, 0xb2).hex(), "#0072b2");
    }
}
