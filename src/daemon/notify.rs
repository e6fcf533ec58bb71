//! systemd notifications (`sd_notify`): `READY=1` once the outputs are open, `WATCHDOG=1` from
//! the fusion task's own tick (so it stops when the loop that emits the heading stops, and
//! systemd restarts us), `STATUS=` lines a person sees in `systemctl status`, `STOPPING=1` at
//! shutdown. Without `NOTIFY_SOCKET` (not under systemd) every call is a no-op.

use sd_notify::NotifyState;

#[derive(Clone, Copy, Debug)]
pub struct Notifier {
    enabled: bool,
}

impl Notifier {
    pub fn new(enabled: bool) -> Notifier {
        Notifier {
            enabled: enabled && std::env::var_os("NOTIFY_SOCKET").is_some(),
        }
    }

    fn send(&self, s: &[NotifyState]) {
        if self.enabled {
            if let Err(e) = sd_notify::notify(false, s) {
                tracing::debug!(error = %e, "sd_notify failed");
            }
        }
    }

    pub fn ready(&self) {
        self.send(&[NotifyState::Ready]);
    }

    pub fn watchdog(&self) {
        self.send(&[NotifyState::Watchdog]);
    }

    pub fn status(&self, s: &str) {
        self.send(&[NotifyState::Status(s)]);
    }

    pub fn stopping(&self) {
        self.send(&[NotifyState::Stopping]);
    }
}
