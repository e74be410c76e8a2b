# Reference values for tests/stats/test_sn_regression.c: three fixed data sets (written here with
# fixed seeds, then kept as CSV) and R survival::survreg fits of log10 N with run-outs
# right-censored (dist = "gaussian" on log10 N, the same model as dist = "lognormal" on N).
# Run from this folder:  Rscript make_ref.R   (R 4.2.2, survival 3.5-3 from Debian)
library(survival)
options(digits = 15)
gen <- !file.exists("runouts.csv")
if (gen) {
  set.seed(11)
  n <- 30
  s_max <- rep(c(0.70, 0.75, 0.80, 0.85, 0.90), each = 6)
  y <- 14 - 12 * s_max + rnorm(n, 0, 0.35)
  lim <- 5.4
  runout <- as.integer(y > lim)
  y[runout == 1] <- lim
  write.csv(data.frame(specimen = sprintf("R%02d", 1:n), s_max = s_max,
                       cycles_to_failure = signif(10^y, 8), runout = runout),
            "runouts.csv", row.names = FALSE, quote = FALSE)
  set.seed(12)
  n <- 36
  s_max <- rep(c(0.70, 0.80, 0.90), 12)
  material <- rep(c("binder", "uhpc"), each = 18)
  curing <- sample(rep(c("air", "steam", "water"), 12))
  y <- 12 - 10 * s_max + 0.4 * (material == "uhpc") + 0.3 * (curing == "steam") -
       0.2 * (curing == "water") + rnorm(n, 0, 0.25)
  runout <- as.integer(y > 5.2)
  y[runout == 1] <- 5.2
  write.csv(data.frame(specimen = sprintf("F%02d", 1:n), material = material, curing = curing,
                       s_max = s_max, cycles_to_failure = signif(10^y, 8), runout = runout),
            "factor.csv", row.names = FALSE, quote = FALSE)
  set.seed(13)
  n <- 40
  s_max <- rep(c(0.70, 0.75, 0.80, 0.85, 0.90), 8)
  material <- rep(c("binder", "uhpc"), 20)
  clinker <- round(runif(n, 0.05, 0.25), 4)
  pore <- round(runif(n, 0.01, 0.10), 4)
  y <- 13 - 11 * s_max + 2 * clinker + 15 * clinker * (s_max - 0.8) +
       1.5 * (material == "uhpc") * (s_max - 0.8) - 8 * pmax(0, pore - 0.05) + rnorm(n, 0, 0.2)
  runout <- as.integer(y > 5.1)
  y[runout == 1] <- 5.1
  write.csv(data.frame(specimen = sprintf("I%02d", 1:n), material = material, s_max = s_max,
                       clinker_ratio = clinker, pore_fraction = pore,
                       cycles_to_failure = signif(10^y, 8), runout = runout),
            "interaction.csv", row.names = FALSE, quote = FALSE)
}
rows <- list()
add <- function(set, fit) {
  b <- coef(fit); se <- sqrt(diag(fit$var))
  for (k in seq_along(b))
    rows[[length(rows) + 1]] <<- data.frame(set = set, index = k - 1, name = names(b)[k],
                                            estimate = b[k], se = se[k])
  rows[[length(rows) + 1]] <<- data.frame(set = set, index = length(b), name = "Log(scale)",
                                          estimate = log(fit$scale), se = se[length(se)])
  rows[[length(rows) + 1]] <<- data.frame(set = set, index = -1, name = "loglik",
                                          estimate = fit$loglik[2], se = NA)
}
d <- read.csv("runouts.csv")
add("runouts", survreg(Surv(log10(cycles_to_failure), 1 - runout) ~ s_max, data = d,
                       dist = "gaussian", control = survreg.control(rel.tolerance = 1e-12)))
d <- read.csv("factor.csv")
add("factor", survreg(Surv(log10(cycles_to_failure), 1 - runout) ~ s_max + material + curing,
                      data = d, dist = "gaussian",
                      control = survreg.control(rel.tolerance = 1e-12)))
f0 <- survreg(Surv(log10(cycles_to_failure), 1 - runout) ~ s_max + material, data = d,
              dist = "gaussian", control = survreg.control(rel.tolerance = 1e-12))
rows[[length(rows) + 1]] <- data.frame(set = "factor", index = -2,
                                       name = "lr_p_curing", se = NA,
                                       estimate = anova(f0, survreg(Surv(log10(cycles_to_failure),
                                         1 - runout) ~ s_max + material + curing, data = d,
                                         dist = "gaussian",
                                         control = survreg.control(rel.tolerance = 1e-12)))[2, "Pr(>Chi)"])
d <- read.csv("interaction.csv")
add("interaction",
    survreg(Surv(log10(cycles_to_failure), 1 - runout) ~ s_max + material + clinker_ratio +
              clinker_ratio:s_max + s_max:material + pmax(0, pore_fraction - 0.05),
            data = d, dist = "gaussian", control = survreg.control(rel.tolerance = 1e-12)))
out <- do.call(rbind, rows)
out$estimate <- sprintf("%.12g", out$estimate)
out$se <- ifelse(is.na(out$se), "", sprintf("%.12g", out$se))
write.csv(out, "survreg_ref.csv", row.names = FALSE)
