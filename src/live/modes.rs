//! Arming and flight modes from each vehicle's `HEARTBEAT` (`base_mode`,
//! `custom_mode`): whether it will follow what `live` sends.
//!
//! Only an armed vehicle in a mode that follows the command kind is planned for:
//!
//! | autopilot | `command = "mission"` | `command = "guided"` |
//! |---|---|---|
//! | ArduPilot Copter (custom_mode) | AUTO (3) | GUIDED (4) |
//! | ArduPilot Plane, Rover, Boat | AUTO (10) | GUIDED (15) |
//! | PX4 (main mode << 16, sub mode << 24) | AUTO.MISSION (4, 4) | OFFBOARD (6), or AUTO.LOITER (4, 3), the mode `DO_REPOSITION` flies in |
//! | any other | `MAV_MODE_FLAG_AUTO_ENABLED` | `MAV_MODE_FLAG_GUIDED_ENABLED` |
//!
//! The others are *waiting*: their readings are still assimilated, and they are
//! planned for at the first replan after they qualify. `live` never arms a vehicle or
//! changes its mode; that stays the operator's, as in QGroundControl.
use mavlink::dialects::ardupilotmega::{MavAutopilot, MavModeFlag, MavType, HEARTBEAT_DATA};

use super::spec::CommandMode;

/// What one heartbeat says about following our commands.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Readiness {
    pub armed: bool,
    /// The mode's name in the autopilot's own terms (`AUTO`, `AUTO.MISSION`, `GUIDED`,
    /// …), or `custom N` when unknown.
    pub mode: String,
    /// Armed, and in a mode that follows the command kind.
    pub follows: bool,
}

/// ArduPilot's vehicle families, which number their modes differently.
fn ardupilot_copter(t: MavType) -> bool {
    use MavType::*;
    matches!(
        t,
        MAV_TYPE_QUADROTOR
            | MAV_TYPE_HEXAROTOR
            | MAV_TYPE_OCTOROTOR
            | MAV_TYPE_TRICOPTER
            | MAV_TYPE_COAXIAL
            | MAV_TYPE_HELICOPTER
            | MAV_TYPE_DODECAROTOR
            | MAV_TYPE_DECAROTOR
    )
}

/// The name of a custom mode.
pub fn mode_name(autopilot: MavAutopilot, mavtype: MavType, custom_mode: u32) -> String {
    let n = match autopilot {
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA if ardupilot_copter(mavtype) => match custom_mode
        {
            0 => Some("STABILIZE"),
            2 => Some("ALT_HOLD"),
            3 => Some("AUTO"),
            4 => Some("GUIDED"),
            5 => Some("LOITER"),
            6 => Some("RTL"),
            9 => Some("LAND"),
            16 => Some("POSHOLD"),
            17 => Some("BRAKE"),
            _ => None,
        },
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => match custom_mode {
            0 => Some("MANUAL"),
            4 => Some("HOLD"),
            10 => Some("AUTO"),
            11 => Some("RTL"),
            12 => Some("LOITER"),
            15 => Some("GUIDED"),
            _ => None,
        },
        MavAutopilot::MAV_AUTOPILOT_PX4 => {
            let (main, sub) = ((custom_mode >> 16) & 0xff, (custom_mode >> 24) & 0xff);
            match (main, sub) {
                (1, _) => Some("MANUAL"),
                (2, _) => Some("ALTCTL"),
                (3, _) => Some("POSCTL"),
                (4, 2) => Some("AUTO.TAKEOFF"),
                (4, 3) => Some("AUTO.LOITER"),
                (4, 4) => Some("AUTO.MISSION"),
                (4, 5) => Some("AUTO.RTL"),
                (4, 6) => Some("AUTO.LAND"),
                (4, _) => Some("AUTO"),
                (5, _) => Some("ACRO"),
                (6, _) => Some("OFFBOARD"),
                (7, _) => Some("STABILIZED"),
                _ => None,
            }
        }
        _ => None,
    };
    n.map_or_else(|| format!("custom {custom_mode}"), String::from)
}

/// Whether `h` says the vehicle follows commands of kind `command` (see the table).
pub fn readiness(h: &HEARTBEAT_DATA, command: CommandMode) -> Readiness {
    let armed = h
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
    let mode = mode_name(h.autopilot, h.mavtype, h.custom_mode);
    let right_mode = match (h.autopilot, command) {
        (MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA | MavAutopilot::MAV_AUTOPILOT_PX4, c) => match c
        {
            CommandMode::Mission => mode == "AUTO" || mode == "AUTO.MISSION",
            CommandMode::Guided => mode == "GUIDED" || mode == "OFFBOARD" || mode == "AUTO.LOITER",
        },
        (_, CommandMode::Mission) => h
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED),
        (_, CommandMode::Guided) => h
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED),
    };
    Readiness {
        armed,
        mode,
        follows: armed && right_mode,
    }
}

/// The `(base_mode flags, custom_mode)` of a vehicle that follows `command` (what an
/// operator would set; fly-sim's heartbeat).
pub fn mode_for(
    autopilot: MavAutopilot,
    mavtype: MavType,
    command: CommandMode,
) -> (MavModeFlag, u32) {
    let flags = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | match command {
            CommandMode::Mission => MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED,
            CommandMode::Guided => MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED,
        };
    let custom = match (autopilot, command) {
        (MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA, CommandMode::Mission) => {
            if ardupilot_copter(mavtype) {
                3
            } else {
                10
            }
        }
        (MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA, CommandMode::Guided) => {
            if ardupilot_copter(mavtype) {
                4
            } else {
                15
            }
        }
        (MavAutopilot::MAV_AUTOPILOT_PX4, CommandMode::Mission) => (4 << 16) | (4 << 24),
        (MavAutopilot::MAV_AUTOPILOT_PX4, CommandMode::Guided) => (4 << 16) | (3 << 24),
        _ => 0,
    };
    (flags, custom)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hb(
        autopilot: MavAutopilot,
        mavtype: MavType,
        armed: bool,
        custom_mode: u32,
    ) -> HEARTBEAT_DATA {
        let mut base_mode = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if armed {
            base_mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        HEARTBEAT_DATA {
            custom_mode,
            mavtype,
            autopilot,
            base_mode,
            ..Default::default()
        }
    }

    #[test]
    fn ardupilot_copter_and_plane_number_their_modes_apart() {
        use MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA as AP;
        let copter = MavType::MAV_TYPE_QUADROTOR;
        let plane = MavType::MAV_TYPE_FIXED_WING;
        let r = readiness(&hb(AP, copter, true, 3), CommandMode::Mission);
        assert_eq!((r.mode.as_str(), r.follows), ("AUTO", true));
        // Copter's 10 is not AUTO; Plane's is.
        assert!(!readiness(&hb(AP, copter, true, 10), CommandMode::Mission).follows);
        assert!(readiness(&hb(AP, plane, true, 10), CommandMode::Mission).follows);
        assert!(readiness(&hb(AP, copter, true, 4), CommandMode::Guided).follows);
        assert!(!readiness(&hb(AP, copter, true, 4), CommandMode::Mission).follows);
        // Disarmed in AUTO, or armed in LOITER / RTL: waiting.
        assert!(!readiness(&hb(AP, copter, false, 3), CommandMode::Mission).follows);
        let rtl = readiness(&hb(AP, copter, true, 6), CommandMode::Mission);
        assert_eq!((rtl.mode.as_str(), rtl.follows), ("RTL", false));
    }

    #[test]
    fn px4_main_and_sub_modes() {
        use MavAutopilot::MAV_AUTOPILOT_PX4 as PX4;
        let q = MavType::MAV_TYPE_QUADROTOR;
        let mission = (4 << 16) | (4 << 24);
        let r = readiness(&hb(PX4, q, true, mission), CommandMode::Mission);
        assert_eq!((r.mode.as_str(), r.follows), ("AUTO.MISSION", true));
        assert!(readiness(&hb(PX4, q, true, 6 << 16), CommandMode::Guided).follows);
        assert!(!readiness(&hb(PX4, q, true, 3 << 16), CommandMode::Guided).follows);
        assert_eq!(mode_name(PX4, q, (4 << 16) | (5 << 24)), "AUTO.RTL");
    }

    #[test]
    fn the_mode_for_a_command_is_one_that_follows_it() {
        for ap in [
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            MavAutopilot::MAV_AUTOPILOT_PX4,
            MavAutopilot::MAV_AUTOPILOT_GENERIC,
        ] {
            for t in [MavType::MAV_TYPE_QUADROTOR, MavType::MAV_TYPE_FIXED_WING] {
                for c in [CommandMode::Mission, CommandMode::Guided] {
                    let (flags, custom) = mode_for(ap, t, c);
                    let h = HEARTBEAT_DATA {
                        custom_mode: custom,
                        mavtype: t,
                        autopilot: ap,
                        base_mode: flags | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
                        ..Default::default()
                    };
                    assert!(readiness(&h, c).follows, "{ap:?} {t:?} {c:?}");
                    let other = match c {
                        CommandMode::Mission => CommandMode::Guided,
                        CommandMode::Guided => CommandMode::Mission,
                    };
                    assert!(
                        !readiness(&h, other).follows,
                        "{ap:?} {t:?} {c:?} vs {other:?}"
                    );
                }
            }
        }
    }
}
