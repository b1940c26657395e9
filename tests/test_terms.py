"""The one term type and set type (imuchar_helpers.terms): their JSON forms are the ones metrics.json holds."""

from __future__ import annotations

import math

from imuchar_helpers.terms import COEFFICIENT_KEYS, ESTIMATE_KEYS, Term, TermSet, plain


def test_plain_keeps_finite_floats_and_nulls_the_rest():
    assert plain(1) == 1.0 and isinstance(plain(1), float)
    assert plain(None) is None and plain(math.nan) is None and plain(-math.inf) is None


def test_an_estimate_writes_value_bounds_method_reason_and_unit():
    term = Term(0.2, 0.1, math.inf, "deg/√h", "slope: −½ line", None, 1.0)
    assert tuple(term.to_json()) == ESTIMATE_KEYS
    assert term.to_json() == {"value": 0.2, "lower": 0.1, "upper": None, "method": "slope: −½ line", "reason": None,
                              "unit": "deg/√h"}
    assert term.scaled(60.0, "deg/h").to_json()["value"] == 12.0


def test_a_coefficient_writes_value_bounds_and_unit():
    term = Term(0.2, 0.1, 0.3, "deg/s")
    assert tuple(term.to_json()) == COEFFICIENT_KEYS and term.resolved


def test_a_gauss_markov_term_carries_its_correlation_time_and_round_trips():
    gm = Term(0.01, 0.008, 0.012, "deg/s", tau_c_s=20.0, tau_c_lower_s=15.0, tau_c_upper_s=math.inf, tau0_s=0.01)
    obj = gm.to_json()
    assert obj == {"sigma": 0.01, "tau_c_s": 20.0, "unit": "deg/s", "lower": {"sigma": 0.008, "tau_c_s": 15.0},
                   "upper": {"sigma": 0.012, "tau_c_s": None}}
    back = Term.from_json(obj)
    assert (back.value, back.lower, back.upper, back.tau_c_s) == (0.01, 0.008, 0.012, 20.0)
    assert back.gauss_markov and back.to_json() == obj


def test_a_term_read_writes_back_the_keys_it_had():
    obj = {"value": None, "upper": 17.4, "reason": "no +½ region"}
    term = Term.from_json(obj)
    assert not term.resolved and term.to_json() == obj


def test_a_set_reads_as_a_mapping_of_terms():
    terms = TermSet.from_json({"N": {"value": 0.1, "unit": "deg/√s"}, "K": {"value": None, "upper": 1.0}},
                              method="fit", rate_unit="deg/s")
    assert list(terms) == ["N", "K"] and len(terms) == 2 and "N" in terms and terms.get("B") is None
    assert terms["N"].resolved and not terms["K"].resolved and terms.method == "fit"
    assert terms.to_json() == {"N": {"value": 0.1, "unit": "deg/√s"}, "K": {"value": None, "upper": 1.0}}
    assert not TermSet.from_json(None)
