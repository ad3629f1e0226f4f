//! Enumerations and the cmdFlags bitmask of `friComm.h`, KUKA's FRI 1.x header.

use core::fmt;
use core::ops::{BitAnd, BitOr, BitOrAssign};

use crate::FriError;

/// `FRI_STATE`, carried in `intf.state` (u16).
///
/// `FRI_STATE_INVALID = -1` would be 0xFFFF on the wire; it is rejected like any other
/// unknown value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u16)]
pub enum FriState {
    /// 0: "internal state only, no active interface" (a zeroed buffer reads as this).
    #[default]
    Off = 0,
    /// 1: monitor mode, data flows, no cyclic commanding.
    Monitor = 1,
    /// 2: command mode, the KRC follows the remote's commands.
    Command = 2,
}

impl FriState {
    /// Decodes `intf.state`.
    pub fn from_wire(value: u16) -> Result<Self, FriError> {
        match value {
            0 => Ok(Self::Off),
            1 => Ok(Self::Monitor),
            2 => Ok(Self::Command),
            _ => Err(FriError::InvalidEnum {
                field: "intf.state",
                value,
            }),
        }
    }

    /// Value on the wire.
    pub fn to_wire(self) -> u16 {
        self as u16
    }

    /// The state's name wherever one is shown (the daemon's status, replay's summary, the
    /// emulator's report): `off`, `monitor`, `command`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Off => "off",
            Self::Monitor => "monitor",
            Self::Command => "command",
        }
    }

    /// The name of an `intf.state` code as logged; `invalid` for a code that is no state.
    pub fn wire_name(value: u16) -> &'static str {
        Self::from_wire(value).map_or(INVALID_NAME, Self::name)
    }
}

/// The name [`FriState::wire_name`] and [`FriQuality::wire_name`] give a code that is not
/// one of theirs.
pub const INVALID_NAME: &str = "invalid";

/// `FRI_QUALITY`, carried in `intf.quality` (u16). Ordered: `Unacceptable < Bad < Ok < Perfect`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
#[repr(u16)]
pub enum FriQuality {
    /// 0: commanding is not allowed.
    #[default]
    Unacceptable = 0,
    /// 1: commanding allowed, poor timing.
    Bad = 1,
    /// 2: commanding allowed.
    Ok = 2,
    /// 3: commanding allowed; the usual KRL gate for `friStart`.
    Perfect = 3,
}

impl FriQuality {
    /// Decodes `intf.quality`.
    pub fn from_wire(value: u16) -> Result<Self, FriError> {
        match value {
            0 => Ok(Self::Unacceptable),
            1 => Ok(Self::Bad),
            2 => Ok(Self::Ok),
            3 => Ok(Self::Perfect),
            _ => Err(FriError::InvalidEnum {
                field: "intf.quality",
                value,
            }),
        }
    }

    /// Value on the wire.
    pub fn to_wire(self) -> u16 {
        self as u16
    }

    /// The level's name wherever one is shown (the daemon's status, replay's summary, the
    /// emulator's report): `unacceptable`, `bad`, `ok`, `perfect`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Unacceptable => "unacceptable",
            Self::Bad => "bad",
            Self::Ok => "ok",
            Self::Perfect => "perfect",
        }
    }

    /// The name of an `intf.quality` code as logged; `invalid` for a code that is no level.
    pub fn wire_name(value: u16) -> &'static str {
        Self::from_wire(value).map_or(INVALID_NAME, Self::name)
    }
}

/// `FRI_CTRL`, the active control strategy reported in `robot.control` (u16).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u16)]
pub enum FriControl {
    /// 0: none of the below.
    #[default]
    Other = 0,
    /// 1: joint position control (KRL strategy 10); only joint positions can be commanded.
    Position = 1,
    /// 2: Cartesian impedance (KRL strategy 20).
    CartesianImpedance = 2,
    /// 3: joint impedance (KRL strategy 30).
    JointImpedance = 3,
}

impl FriControl {
    /// Decodes `robot.control`.
    pub fn from_wire(value: u16) -> Result<Self, FriError> {
        match value {
            0 => Ok(Self::Other),
            1 => Ok(Self::Position),
            2 => Ok(Self::CartesianImpedance),
            3 => Ok(Self::JointImpedance),
            _ => Err(FriError::InvalidEnum {
                field: "robot.control",
                value,
            }),
        }
    }

    /// Value on the wire.
    pub fn to_wire(self) -> u16 {
        self as u16
    }
}

/// KRL `$stiffness.strategy` codes, the values the request/acknowledge handshake puts in
/// `$FRI_FRM_INT[15]` (reported back by the KRC as [`FriControl`] 1/2/3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ControlStrategy {
    /// 10: joint position control.
    #[default]
    JointPosition,
    /// 20: Cartesian impedance control.
    CartesianImpedance,
    /// 30: joint impedance control.
    JointImpedance,
}

impl ControlStrategy {
    /// The KRL code (10, 20, 30).
    pub fn krl_code(self) -> i32 {
        match self {
            Self::JointPosition => 10,
            Self::CartesianImpedance => 20,
            Self::JointImpedance => 30,
        }
    }

    /// Decodes a KRL code.
    pub fn from_krl_code(code: i32) -> Option<Self> {
        match code {
            10 => Some(Self::JointPosition),
            20 => Some(Self::CartesianImpedance),
            30 => Some(Self::JointImpedance),
            _ => None,
        }
    }

    /// The `robot.control` value the KRC reports once this strategy is active.
    pub fn reported_control(self) -> FriControl {
        match self {
            Self::JointPosition => FriControl::Position,
            Self::CartesianImpedance => FriControl::CartesianImpedance,
            Self::JointImpedance => FriControl::JointImpedance,
        }
    }
}

/// `cmd.cmdFlags` (u32): which command fields the KRC should use.
///
/// Unknown bits are kept as received ("subject to change" in `friComm.h`); the KRC side can
/// reject them with [`CmdFlags::unsupported_bits`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct CmdFlags(u32);

impl CmdFlags {
    /// No command field used.
    pub const NONE: Self = Self(0);
    /// `cmd.jntPos`, rad.
    pub const JNTPOS: Self = Self(0x0001);
    /// Joint velocity: defined but commented out in `friComm.h` ("currently not supported").
    pub const JNTVEL: Self = Self(0x0002);
    /// `cmd.addJntTrq`, Nm.
    pub const JNTTRQ: Self = Self(0x0004);
    /// `cmd.jntStiffness`, Nm/rad.
    pub const JNTSTIFF: Self = Self(0x0010);
    /// `cmd.jntDamping`, normalised.
    pub const JNTDAMP: Self = Self(0x0020);
    /// `cmd.cartPos`, 3x4 frame.
    pub const CARTPOS: Self = Self(0x0100);
    /// Cartesian velocity: not supported by the KRC.
    pub const CARTVEL: Self = Self(0x0200);
    /// `cmd.addTcpFT`, N / Nm.
    pub const TCPFT: Self = Self(0x0400);
    /// `cmd.cartStiffness`.
    pub const CARTSTIFF: Self = Self(0x1000);
    /// `cmd.cartDamping`.
    pub const CARTDAMP: Self = Self(0x2000);

    /// Bits the KRC accepts.
    pub const SUPPORTED: Self =
        Self(0x0001 | 0x0004 | 0x0010 | 0x0020 | 0x0100 | 0x0400 | 0x1000 | 0x2000);

    /// From raw bits, keeping unknown ones.
    pub const fn from_bits_retain(bits: u32) -> Self {
        Self(bits)
    }

    /// Raw bits.
    pub const fn bits(self) -> u32 {
        self.0
    }

    /// True when every bit of `other` is set.
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// Bits set here that the KRC does not support (velocity bits and undefined bits).
    pub const fn unsupported_bits(self) -> u32 {
        self.0 & !Self::SUPPORTED.0
    }

    /// The flags clients set for a control strategy (as the Stanford FRI Library and the OROCOS
    /// `lwr_fri` component do):
    /// position -> JNTPOS; joint impedance -> JNTPOS|JNTTRQ|JNTSTIFF|JNTDAMP (0x0035);
    /// Cartesian impedance -> CARTPOS|TCPFT|CARTSTIFF|CARTDAMP (0x3500); other -> none.
    pub const fn for_control(control: FriControl) -> Self {
        match control {
            FriControl::Position => Self::JNTPOS,
            FriControl::JointImpedance => Self(0x0035),
            FriControl::CartesianImpedance => Self(0x3500),
            FriControl::Other => Self::NONE,
        }
    }
}

impl fmt::Debug for CmdFlags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CmdFlags(0x{:04x})", self.0)
    }
}

impl BitOr for CmdFlags {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        Self(self.0 | rhs.0)
    }
}

impl BitOrAssign for CmdFlags {
    fn bitor_assign(&mut self, rhs: Self) {
        self.0 |= rhs.0;
    }
}

impl BitAnd for CmdFlags {
    type Output = Self;
    fn bitand(self, rhs: Self) -> Self {
        Self(self.0 & rhs.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_state_and_quality_has_one_distinct_name() {
        let states = [FriState::Off, FriState::Monitor, FriState::Command];
        let names: Vec<&str> = states.iter().map(|s| s.name()).collect();
        assert_eq!(names, ["off", "monitor", "command"]);
        for s in states {
            assert_eq!(FriState::wire_name(s.to_wire()), s.name());
        }
        assert_eq!(FriState::wire_name(3), INVALID_NAME);
        assert_eq!(FriState::wire_name(u16::MAX), INVALID_NAME);
        let levels = [
            FriQuality::Unacceptable,
            FriQuality::Bad,
            FriQuality::Ok,
            FriQuality::Perfect,
        ];
        let names: Vec<&str> = levels.iter().map(|q| q.name()).collect();
        assert_eq!(names, ["unacceptable", "bad", "ok", "perfect"]);
        for q in levels {
            assert_eq!(FriQuality::wire_name(q.to_wire()), q.name());
        }
        assert_eq!(FriQuality::wire_name(4), INVALID_NAME);
    }

    #[test]
    fn enums_round_trip_and_reject_unknown() {
        for v in 0..=u16::MAX {
            if let Ok(s) = FriState::from_wire(v) {
                assert_eq!(s.to_wire(), v);
            } else {
                assert!(v > 2);
            }
            if let Ok(q) = FriQuality::from_wire(v) {
                assert_eq!(q.to_wire(), v);
            } else {
                assert!(v > 3);
            }
            if let Ok(c) = FriControl::from_wire(v) {
                assert_eq!(c.to_wire(), v);
            } else {
                assert!(v > 3);
            }
        }
        assert_eq!(
            FriState::from_wire(0xFFFF),
            Err(FriError::InvalidEnum {
                field: "intf.state",
                value: 0xFFFF
            })
        );
    }

    #[test]
    fn flag_values_match_header() {
        assert_eq!(
            CmdFlags::for_control(FriControl::JointImpedance).bits(),
            0x0035
        );
        assert_eq!(
            (CmdFlags::JNTPOS | CmdFlags::JNTTRQ | CmdFlags::JNTSTIFF | CmdFlags::JNTDAMP).bits(),
            0x0035
        );
        assert_eq!(
            (CmdFlags::CARTPOS | CmdFlags::TCPFT | CmdFlags::CARTSTIFF | CmdFlags::CARTDAMP).bits(),
            0x3500
        );
        assert_eq!(CmdFlags::JNTVEL.unsupported_bits(), 0x0002);
        assert_eq!(CmdFlags::CARTVEL.unsupported_bits(), 0x0200);
        assert_eq!(CmdFlags::from_bits_retain(0x3535).unsupported_bits(), 0);
        assert!(CmdFlags::from_bits_retain(0x0035).contains(CmdFlags::JNTSTIFF));
        assert!(!CmdFlags::JNTPOS.contains(CmdFlags::JNTTRQ));
    }

    #[test]
    fn strategy_codes() {
        for s in [
            ControlStrategy::JointPosition,
            ControlStrategy::CartesianImpedance,
            ControlStrategy::JointImpedance,
        ] {
            assert_eq!(ControlStrategy::from_krl_code(s.krl_code()), Some(s));
        }
        assert_eq!(ControlStrategy::from_krl_code(0), None);
        assert_eq!(
            ControlStrategy::JointImpedance.reported_control(),
            FriControl::JointImpedance
        );
    }
}
