//! Device choice and the libtorch facts `taxel doctor` reports.

use std::path::Path;
use std::str::FromStr;

use serde::Serialize;
use tch::Device;

use crate::Error;

/// `--device auto|cpu|cuda` of the training commands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DeviceChoice {
    /// A GPU when libtorch sees a working one, else the CPU.
    #[default]
    Auto,
    Cpu,
    Cuda,
}

impl FromStr for DeviceChoice {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "auto" => Ok(Self::Auto),
            "cpu" => Ok(Self::Cpu),
            "cuda" => Ok(Self::Cuda),
            other => Err(Error::UnknownDevice(other.to_owned())),
        }
    }
}

impl DeviceChoice {
    /// The device to train on; asking for CUDA where there is none is an error, not a fallback.
    pub fn resolve(self) -> Result<Device, Error> {
        match self {
            Self::Cpu => Ok(Device::Cpu),
            Self::Auto => Ok(Device::cuda_if_available()),
            Self::Cuda if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
            Self::Cuda => Err(Error::CudaUnavailable { why: cuda_absence_reason() }),
        }
    }
}

fn cuda_absence_reason() -> &'static str {
    if linked_variant().as_deref() == Some("cuda") {
        "the CUDA build is linked; is a driver and a GPU present?"
    } else {
        "this build links the CPU libtorch; run `TAXEL_CUDA=1 make setup` and rebuild"
    }
}

/// Where the linked libtorch lives, as the build script saw it.
pub fn libtorch_lib_dir() -> &'static Path {
    Path::new(env!("TAXEL_LIBTORCH_LIB"))
}

/// `cpu` or `cuda`: which wheel `scripts/setup.sh` installed.
fn linked_variant() -> Option<String> {
    let file = libtorch_lib_dir().join("../../variant");
    std::fs::read_to_string(file).ok().map(|s| s.trim().to_owned())
}

/// The torch version from the wheel's `torch/version.py` (`__version__ = '2.13.0+cu130'`).
fn libtorch_version() -> Option<String> {
    let text = std::fs::read_to_string(libtorch_lib_dir().join("../version.py")).ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("__version__ = "))
        .map(|v| v.trim_matches(|c| c == '\'' || c == '"').to_owned())
}

#[derive(Debug, Serialize)]
pub struct TorchReport {
    pub libtorch_dir: String,
    pub libtorch_version: Option<String>,
    pub variant: Option<String>,
    pub threads: i32,
    /// The cores this process may use (CPU affinity, cgroup quota).
    pub usable_cores: usize,
    /// Whether the threads follow the free cores (no number fixed them).
    pub follows_free_cores: bool,
    /// `OMP_WAIT_POLICY` as libtorch's OpenMP read it (`taxel` starts taxel-lab with PASSIVE
    /// where the threads are fixed above one).
    pub wait_policy: Option<String>,
    pub cuda_available: bool,
    pub cuda_devices: i64,
    pub cudnn_available: bool,
}

/// What libtorch this binary runs on and which devices it can use.
pub fn report() -> TorchReport {
    TorchReport {
        libtorch_dir: libtorch_lib_dir().display().to_string(),
        libtorch_version: libtorch_version(),
        variant: linked_variant(),
        threads: tch::get_num_threads(),
        usable_cores: crate::threads::usable_cores(),
        follows_free_cores: crate::threads::following(),
        wait_policy: crate::threads::wait_policy(),
        cuda_available: tch::Cuda::is_available(),
        cuda_devices: tch::Cuda::device_count(),
        cudnn_available: tch::Cuda::cudnn_is_available(),
    }
}

impl std::fmt::Display for TorchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let yes = |b: bool| if b { "available" } else { "not available" };
        write!(
            f,
            "libtorch {} ({}) at {}\nthreads: {} of {} usable cores{}, OpenMP waiting {}\nCUDA: {} \
             ({} devices, cuDNN {})",
            self.libtorch_version.as_deref().unwrap_or("of unknown version"),
            self.variant.as_deref().unwrap_or("unknown build"),
            self.libtorch_dir,
            self.threads,
            self.usable_cores,
            if self.follows_free_cores { " (following the free cores)" } else { "" },
            match self.wait_policy.as_deref() {
                Some(p) => p.to_lowercase(),
                None => "as OpenMP's default (spins, then sleeps)".to_owned(),
            },
            yes(self.cuda_available),
            self.cuda_devices,
            yes(self.cudnn_available),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_resolves_and_unknown_is_refused() {
        assert_eq!(DeviceChoice::from_str("cpu").unwrap().resolve().unwrap(), Device::Cpu);
        assert!(matches!(DeviceChoice::from_str("tpu"), Err(Error::UnknownDevice(_))));
    }

    #[test]
    fn report_finds_the_installed_wheel() {
        let r = report();
        assert!(r.libtorch_version.as_deref().unwrap_or("").starts_with("2.13.0"), "{r:?}");
        assert!(r.to_string().starts_with("libtorch 2.13.0"), "{r}");
    }
}
