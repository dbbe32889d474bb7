//! The simulated bench `gantry paper` runs on: `realistic` (default) or `ideal`.

use gantry_sim::{TruthConfig, REALISTIC_NOISE_STD_M};

use crate::scenario::Scenario;

/// Which bench the paper's experiment runs on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Bench {
    /// Every truth-plant effect on at its default (`TruthConfig::realistic`: stiction and
    /// Stribeck friction, beam modes, ripple, cogging, current-loop lag, force-constant
    /// tolerance, cable drag, base vibration, a payload change at 12 s, encoder interpolation
    /// error), the one-sample computation delay on and 0.1 µm of encoder noise.
    #[default]
    Realistic,
    /// The idealized bench of the scenario files: the controllers' own model structure, no
    /// delay, no noise.
    Ideal,
}

impl Bench {
    /// Name as on the command line.
    pub fn label(self) -> &'static str {
        match self {
            Self::Realistic => "realistic",
            Self::Ideal => "ideal",
        }
    }

    /// Puts the scenario on this bench (`Ideal` leaves it as loaded).
    pub fn apply(self, sc: &mut Scenario) {
        if self == Self::Realistic {
            sc.sim.truth = TruthConfig::realistic();
            sc.sim.computation_delay = true;
            if !sc.sim.sensors.ideal {
                sc.sim.sensors.noise_std_m = REALISTIC_NOISE_STD_M;
            }
        }
    }
}
