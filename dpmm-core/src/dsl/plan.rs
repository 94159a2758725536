//! Names and sources of the update rules that `dpmm::model!` writes into a
//! generated sampler's plan ([`crate::model::PlanStep`]), so plans from
//! different models use one vocabulary.

/// `beta | rest`: Gaussian conditional of linear-Gaussian coefficients.
pub const NORMAL_LINEAR: (&str, &str) = (
    "Normal prior x linear-Gaussian likelihood -> Normal (Cholesky of the precision)",
    "paper Eq. 11; MATH.md section 4",
);
/// `tau2 | rest`: exponential mixing scale of a Normal variance.
pub const EXPONENTIAL_SCALE: (&str, &str) = (
    "Exponential prior x Normal variance scale -> 1/tau2 ~ InverseGaussian",
    "paper Eq. 12; MATH.md section 4",
);
/// `sigma2 | rest`: inverse-gamma (or Jeffreys) prior on a Normal variance factor.
pub const INVGAMMA_VARIANCE: (&str, &str) = (
    "InvGamma/Jeffreys prior x Normal variance factor -> InvGamma",
    "MATH.md section 4 (shape (N + K p)/2, correcting paper Eq. 13)",
);
/// `lambda2 | rest`: gamma prior on an exponential rate factor.
pub const GAMMA_RATE: (&str, &str) = (
    "Gamma prior x Exponential rate factor -> Gamma",
    "paper Eq. 14; MATH.md section 4",
);
/// `alpha | rest`: Escobar-West.
pub const ESCOBAR_WEST: (&str, &str) = (
    "Gamma prior x DP concentration -> Escobar-West auxiliary update",
    "Escobar & West (1995); MATH.md section 4",
);
/// Assignments by Neal's Algorithm 8 with integrated auxiliary components.
pub const ALGORITHM8: (&str, &str) = (
    "DP assignments: Neal Algorithm 8, auxiliary scales, coefficients integrated (exact)",
    "Neal (2000) Alg. 8; MATH.md section 6",
);
/// Assignments by Neal's Algorithm 2 with the paper's Laplace marginal.
pub const ALGORITHM2_LAPLACE: (&str, &str) = (
    "DP assignments: Neal Algorithm 2 with the paper's Laplace marginal (approximate)",
    "Neal (2000) Alg. 2; paper Appendix A; MATH.md section 5",
);
/// Assignments by Neal's Algorithm 2 with the conjugate Gaussian marginal.
pub const ALGORITHM2_GAUSSIAN: (&str, &str) = (
    "DP assignments: Neal Algorithm 2 with the conjugate Gaussian marginal (exact)",
    "Neal (2000) Alg. 2; MATH.md section 6",
);
