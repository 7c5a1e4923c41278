//! The scenario reader (`Scenario::parse`) and, for a scenario it accepts, the
//! flight (`Scenario::fly`): never a panic, errors located.
#![no_main]
use libfuzzer_sys::fuzz_target;
use reentry_fit::error::Error;
use reentry_fit::scenario::Scenario;
use reentry_fit_fuzz::check_located;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.toml");
    let text = match reentry_fit::io::text::utf8(path, data) {
        Ok(t) => t,
        Err(e) => {
            check_located::<()>(Err(e));
            return;
        }
    };
    let Some(s) = check_located(Scenario::parse(path, text)) else {
        return;
    };
    match s.fly() {
        Ok(traj) => {
            assert!(traj.t_end_s() > traj.t_start_s());
            let y = traj.state_at(traj.t_end_s());
            assert!(y.iter().all(|v| v.is_finite()), "final state {y:?}");
        }
        Err(Error::Input(e)) => {
            check_located::<()>(Err(e));
        }
        // The integrator may give up (a pole, too many steps): exit code 1, said.
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
