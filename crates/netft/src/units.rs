//! Unit strings and codes of the Net F/T configuration (`scfgfu`/`scfgtu`, `cfgfu`/`cfgtu`) and
//! their SI factors.

/// Normalises a unit string for matching: ASCII lower case, without `-`, spaces, `.` and `·`.
fn normalise(text: &str, out: &mut [u8; 16]) -> Option<usize> {
    let mut len = 0;
    for ch in text.trim().chars() {
        if matches!(ch, '-' | ' ' | '.' | '·' | '*' | '_') {
            continue;
        }
        if !ch.is_ascii() || len == out.len() {
            return None;
        }
        out[len] = ch.to_ascii_lowercase() as u8;
        len += 1;
    }
    Some(len)
}

macro_rules! unit_enum {
    (
        $(#[$meta:meta])* $name:ident, si = $si:literal {
            $( $(#[$vmeta:meta])* $variant:ident = ($code:literal, $label:literal, $factor:expr, [$($alias:literal),*]) ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[$vmeta])* $variant, )*
        }

        impl $name {
            /// Every unit, in code order.
            pub const ALL: &'static [Self] = &[$(Self::$variant),*];

            #[doc = concat!("Multiply a value in this unit by this to get ", $si, ".")]
            #[must_use]
            pub const fn to_si(self) -> f64 {
                match self { $(Self::$variant => $factor,)* }
            }

            /// The Net F/T unit code (`cfgfu` / `cfgtu`).
            #[must_use]
            pub const fn code(self) -> u8 {
                match self { $(Self::$variant => $code,)* }
            }

            /// The unit string written in generated XML (`scfgfu` / `scfgtu`).
            #[must_use]
            pub const fn label(self) -> &'static str {
                match self { $(Self::$variant => $label,)* }
            }

            /// Decodes a unit code.
            #[must_use]
            pub const fn from_code(code: u8) -> Option<Self> {
                match code { $($code => Some(Self::$variant),)* _ => None }
            }

            /// Decodes a unit string (case-insensitive; `-`, spaces and dots ignored).
            #[must_use]
            pub fn from_label(text: &str) -> Option<Self> {
                let mut buf = [0u8; 16];
                let len = normalise(text, &mut buf)?;
                let key = &buf[..len];
                $( if [$($alias),*].iter().any(|alias: &&str| alias.as_bytes() == key) {
                    return Some(Self::$variant);
                } )*
                None
            }
        }
    };
}

unit_enum! {
    /// Force units of the Net F/T.
    ForceUnit, si = "N" {
        /// Pound-force.
        PoundForce = (1, "lbf", 4.448_221_615_260_5, ["lbf", "lb"]),
        /// Newton.
        Newton = (2, "N", 1.0, ["n"]),
        /// Kilopound-force.
        KiloPoundForce = (3, "klbf", 4_448.221_615_260_5, ["klbf", "klb"]),
        /// Kilonewton.
        KiloNewton = (4, "kN", 1_000.0, ["kn"]),
        /// Kilogram-force.
        KilogramForce = (5, "kgf", 9.806_65, ["kgf"]),
        /// Gram-force.
        GramForce = (6, "gf", 0.009_806_65, ["gf"]),
    }
}

unit_enum! {
    /// Torque units of the Net F/T.
    TorqueUnit, si = "N·m" {
        /// Pound-force inch.
        PoundForceInch = (1, "lbf-in", 0.112_984_829_027_616_7, ["lbfin", "inlbf", "lbin"]),
        /// Pound-force foot.
        PoundForceFoot = (2, "lbf-ft", 1.355_817_948_331_400_4, ["lbfft", "ftlbf", "lbft"]),
        /// Newton metre.
        NewtonMetre = (3, "Nm", 1.0, ["nm"]),
        /// Newton millimetre.
        NewtonMillimetre = (4, "Nmm", 0.001, ["nmm"]),
        /// Kilogram-force centimetre.
        KilogramForceCentimetre = (5, "kgf-cm", 0.098_066_5, ["kgfcm"]),
        /// Kilonewton metre.
        KiloNewtonMetre = (6, "kNm", 1_000.0, ["knm"]),
    }
}

/// Length units of the tool transform (`scfgtdu`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LengthUnit {
    /// Millimetre.
    Millimetre,
    /// Centimetre.
    Centimetre,
    /// Metre.
    Metre,
    /// Inch.
    Inch,
    /// Foot.
    Foot,
}

impl LengthUnit {
    /// Multiply by this to get metres.
    #[must_use]
    pub const fn to_si(self) -> f64 {
        match self {
            Self::Millimetre => 0.001,
            Self::Centimetre => 0.01,
            Self::Metre => 1.0,
            Self::Inch => 0.0254,
            Self::Foot => 0.3048,
        }
    }

    /// Label written in generated XML.
    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::Millimetre => "mm",
            Self::Centimetre => "cm",
            Self::Metre => "m",
            Self::Inch => "in",
            Self::Foot => "ft",
        }
    }

    /// Decodes a label (case-insensitive).
    #[must_use]
    pub fn from_label(text: &str) -> Option<Self> {
        let mut buf = [0u8; 16];
        let len = normalise(text, &mut buf)?;
        Some(match &buf[..len] {
            b"mm" | b"millimeter" | b"millimetre" | b"millimeters" | b"millimetres" => {
                Self::Millimetre
            }
            b"cm" => Self::Centimetre,
            b"m" | b"meter" | b"metre" | b"meters" | b"metres" => Self::Metre,
            b"in" | b"inch" | b"inches" => Self::Inch,
            b"ft" | b"foot" | b"feet" => Self::Foot,
            _ => return None,
        })
    }
}

/// Angle units of the tool transform (`scfgtau`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AngleUnit {
    /// Degrees.
    Degree,
    /// Radians.
    Radian,
}

impl AngleUnit {
    /// Multiply by this to get radians.
    #[must_use]
    pub const fn to_si(self) -> f64 {
        match self {
            Self::Degree => core::f64::consts::PI / 180.0,
            Self::Radian => 1.0,
        }
    }

    /// Label written in generated XML.
    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::Degree => "degrees",
            Self::Radian => "radians",
        }
    }

    /// Decodes a label (case-insensitive).
    #[must_use]
    pub fn from_label(text: &str) -> Option<Self> {
        let mut buf = [0u8; 16];
        let len = normalise(text, &mut buf)?;
        Some(match &buf[..len] {
            b"deg" | b"degree" | b"degrees" => Self::Degree,
            b"rad" | b"radian" | b"radians" => Self::Radian,
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_codes_and_spellings() {
        for &unit in ForceUnit::ALL {
            assert_eq!(ForceUnit::from_label(unit.label()), Some(unit));
            assert_eq!(ForceUnit::from_code(unit.code()), Some(unit));
        }
        for &unit in TorqueUnit::ALL {
            assert_eq!(TorqueUnit::from_label(unit.label()), Some(unit));
            assert_eq!(TorqueUnit::from_code(unit.code()), Some(unit));
        }
        for spelling in ["Nm", "N-m", "N m", "nm", "N·m"] {
            assert_eq!(
                TorqueUnit::from_label(spelling),
                Some(TorqueUnit::NewtonMetre)
            );
        }
        for spelling in ["Nmm", "N-mm"] {
            assert_eq!(
                TorqueUnit::from_label(spelling),
                Some(TorqueUnit::NewtonMillimetre)
            );
        }
        assert_eq!(ForceUnit::from_label("N"), Some(ForceUnit::Newton));
        assert_eq!(ForceUnit::from_label("furlong"), None);
        assert_eq!(ForceUnit::from_label("ÑÑÑ"), None);
        assert_eq!(ForceUnit::from_code(0), None);
        assert_eq!(LengthUnit::from_label("mm"), Some(LengthUnit::Millimetre));
        assert_eq!(AngleUnit::from_label("Degrees"), Some(AngleUnit::Degree));
    }
}
