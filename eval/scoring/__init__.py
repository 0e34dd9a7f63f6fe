"""The nuPlan-style scores (OLS, NR-CLS, R-CLS) as pure functions of episode logs (scores.py); no simulator here."""
