#!/usr/bin/env Rscript
# Reference numbers for toonface's mixed ANOVA, from the software
# statisticians trust: afex::aov_ez (type 3 and type 2, which call
# car::Anova on the multivariate lm) and car::Anova directly on
# O'Brien & Kaiser's data.
#
#   Rscript tests/r/make_reference.R [OUT_DIR]
#
# Reads tests/r/designs.json (one entry per design: file, dv, id, within,
# between, observed) and the CSVs in tests/r/data/; writes one JSON per
# design and type to OUT_DIR (default tests/r/reference/).
suppressPackageStartupMessages({
  library(afex)
  library(car)
  library(jsonlite)
})
args <- commandArgs(trailingOnly = FALSE)
here <- dirname(normalizePath(sub("^--file=", "", args[grep("^--file=", args)])))
trail <- commandArgs(trailingOnly = TRUE)
out_dir <- if (length(trail) >= 1) trail[1] else file.path(here, "reference")
dir.create(out_dir, showWarnings = FALSE, recursive = TRUE)
afex_options(check_contrasts = TRUE)

num <- function(x) ifelse(is.na(x) | is.nan(x), NA, unname(x))

effects_table <- function(fit, observed) {
  s <- suppressWarnings(summary(fit$Anova, multivariate = FALSE))
  if (is.null(s$univariate.tests)) {  # between-subjects only
    u <- s <- fit$Anova
    stop("between-only designs are not part of the reference")
  }
  u <- s$univariate.tests
  a <- suppressWarnings(anova(fit, es = c("pes", "ges"), correction = "none", observed = observed,
                              intercept = FALSE))
  eff <- rownames(a)
  adj <- s$pval.adjustments
  sph <- s$sphericity.tests
  rows <- lapply(eff, function(e) {
    list(
      effect = e,
      df1 = num(u[e, "num Df"]), df2 = num(u[e, "den Df"]),
      ss = num(u[e, "Sum Sq"]), ss_error = num(u[e, "Error SS"]),
      ms_error = num(a[e, "MSE"]),
      F = num(u[e, "F value"]), p = num(u[e, "Pr(>F)"]),
      pes = num(a[e, "pes"]), ges = num(a[e, "ges"]),
      eps_gg = if (!is.null(adj) && e %in% rownames(adj)) num(adj[e, "GG eps"]) else NA,
      p_gg = if (!is.null(adj) && e %in% rownames(adj)) num(adj[e, "Pr(>F[GG])"]) else NA,
      eps_hf = if (!is.null(adj) && e %in% rownames(adj)) num(adj[e, "HF eps"]) else NA,
      p_hf = if (!is.null(adj) && e %in% rownames(adj)) num(adj[e, "Pr(>F[HF])"]) else NA,
      mauchly_w = if (!is.null(sph) && e %in% rownames(sph)) num(sph[e, "Test statistic"]) else NA,
      mauchly_p = if (!is.null(sph) && e %in% rownames(sph)) num(sph[e, "p-value"]) else NA
    )
  })
  rows
}

designs <- fromJSON(file.path(here, "designs.json"), simplifyVector = FALSE)
for (d in designs) {
  data <- read.csv(file.path(here, "data", d$file), stringsAsFactors = FALSE)
  data[[d$id]] <- as.character(data[[d$id]])
  within <- unlist(d$within)
  between <- if (length(d$between)) unlist(d$between) else NULL
  observed <- if (length(d$observed)) unlist(d$observed) else NULL
  for (type in c(3, 2)) {
    dropped <- character(0)
    fit <- withCallingHandlers(
      aov_ez(d$id, d$dv, data, within = within, between = between, observed = observed,
             type = type, fun_aggregate = mean, include_aov = FALSE),
      warning = function(w) invokeRestart("muffleWarning"),
      message = function(m) invokeRestart("muffleMessage")
    )
    inc <- attr(fit, "incomplete_cases")
    if (!is.null(inc)) dropped <- as.character(inc)
    out <- list(
      design = d$name, software = paste0("R ", getRversion(), "; afex ", packageVersion("afex"),
                                         "; car ", packageVersion("car")),
      call = sprintf("aov_ez('%s', '%s', within = c(%s), between = c(%s), type = %d)", d$id, d$dv,
                     paste(within, collapse = ", "), paste(between, collapse = ", "), type),
      ss_type = type, dropped_participants = I(dropped),
      effects = effects_table(fit, observed)
    )
    write(toJSON(out, auto_unbox = TRUE, digits = NA, na = "null", pretty = TRUE),
          file.path(out_dir, sprintf("%s_type%d.json", d$name, type)))
  }
}

# car::Anova directly on the multivariate lm of O'Brien & Kaiser (1985),
# the example of ?Anova in car: type 3 with sum-to-zero contrasts.
ok <- read.csv(file.path(here, "data", "OBrienKaiser_wide.csv"), stringsAsFactors = TRUE)
phase <- factor(rep(c("pretest", "posttest", "followup"), c(5, 5, 5)),
                levels = c("pretest", "posttest", "followup"))
hour <- ordered(rep(1:5, 3))
idata <- data.frame(phase, hour)
resp <- as.matrix(ok[, c(paste0("pre.", 1:5), paste0("post.", 1:5), paste0("fup.", 1:5))])
mod <- lm(resp ~ treatment * gender, data = ok,
          contrasts = list(treatment = "contr.sum", gender = "contr.sum"))
av <- Anova(mod, idata = idata, idesign = ~ phase * hour, type = 3)
s <- suppressWarnings(summary(av, multivariate = FALSE))
u <- s$univariate.tests
rows <- lapply(rownames(u)[-1], function(e) list(
  effect = e, df1 = num(u[e, "num Df"]), df2 = num(u[e, "den Df"]), ss = num(u[e, "Sum Sq"]),
  ss_error = num(u[e, "Error SS"]), F = num(u[e, "F value"]), p = num(u[e, "Pr(>F)"]),
  eps_gg = if (e %in% rownames(s$pval.adjustments)) num(s$pval.adjustments[e, "GG eps"]) else NA,
  eps_hf = if (e %in% rownames(s$pval.adjustments)) num(s$pval.adjustments[e, "HF eps"]) else NA,
  mauchly_w = if (e %in% rownames(s$sphericity.tests)) num(s$sphericity.tests[e, "Test statistic"]) else NA,
  mauchly_p = if (e %in% rownames(s$sphericity.tests)) num(s$sphericity.tests[e, "p-value"]) else NA
))
write(toJSON(list(design = "OBrienKaiser", software = paste0("car ", packageVersion("car")),
                  call = "Anova(lm(cbind(pre.1..fup.5) ~ treatment*gender), idesign = ~phase*hour, type = 3)",
                  effects = rows), auto_unbox = TRUE, digits = NA, na = "null", pretty = TRUE),
      file.path(out_dir, "OBrienKaiser_car_type3.json"))

# The studentized range distribution for the Newman-Keuls reference.
grid <- expand.grid(q = c(0.5, 1.7, 2.9, 3.6, 4.4, 5.8, 7.5), nmeans = c(2, 3, 5, 10, 14), df = c(4, 16, 64, 72, 1000))
grid$p <- ptukey(grid$q, grid$nmeans, grid$df, lower.tail = FALSE)
write(toJSON(grid, digits = NA, pretty = FALSE), file.path(out_dir, "ptukey.json"))
