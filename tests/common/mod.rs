//! Configs the integration tests share.

use _rhex::params::{Config, TorqueModel, TouchdownRule};

/// A conservative SLIP as a limit of the plant (no hip torque, no damping), touching down by `touchdown`.
/// A stiffer leg and a faster start keep this (unstable, as SLIPs are) gait up for a few strides.
pub fn slip_config(touchdown: TouchdownRule) -> Config {
    let mut c = Config::for_preset("jogging").unwrap();
    c.plant.torque = TorqueModel::Off;
    c.plant.touchdown = touchdown;
    c.plant.touchdown_angle = -0.3;
    c.robot.c = 0.0;
    c.robot.k = 6000.0;
    c.initial.speed = Some(1.6);
    c.initial.heading = 0.0;
    c
}
