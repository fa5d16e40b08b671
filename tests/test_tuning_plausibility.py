"""partition_note: the partition's conditioning along the motion, and a better one named."""

import re

from holoforce.scenario import load_scenario
from holoforce.tuning.plausibility import partition_note, plausibility_notes


def test_the_papers_partition_is_within_a_factor_three_of_the_best():
    sc = load_scenario("paper_two_link")
    assert partition_note(sc) is None and plausibility_notes(sc) == []


def test_a_poorer_partition_than_asked_names_the_better_joint_and_the_ratings():
    note = partition_note(load_scenario("paper_two_link"), fraction=0.5)
    assert note is not None
    assert "q2 = ['joint2'] is poorly conditioned" in note and "partition = ['joint1']" in note
    found = re.search(r"= ([0-9.]+), against ([0-9.]+) for q2", note)  # σmin(A2*)/σmax(A*)
    assert found and float(found[1]) < 0.5 * float(found[2])


def test_the_best_partition_is_never_flagged():
    sc = load_scenario("paper_two_link")
    assert partition_note(sc, fraction=1.0) is not None  # joint2 rates below joint1
    assert partition_note(sc, fraction=0.0) is None
