import numpy as np

from diagrams.protocol.rollout import RolloutRunner


def test_link_wrenches_balance_the_contact_forces_on_the_object(hand, can, power_grasp):
    runner = RolloutRunner(hand, can, verification=True)
    runner.verify(power_grasp)
    station, context = runner.diagram, runner.context
    wrenches = station.GetOutputPort("hand.contact_wrenches").Eval(context).reshape(len(hand.tactile_links), 6)
    contacts = station.GetOutputPort("contact_results").Eval(context)
    X_WB = station.GetOutputPort("body_poses").Eval(context)
    plant = runner.plant
    object_index = plant.GetBodyByName("object").index()
    f_object_W = np.zeros(3)
    for i in range(contacts.num_point_pair_contacts()):
        info = contacts.point_pair_contact_info(i)
        sign = 1.0 if info.bodyB_index() == object_index else -1.0
        f_object_W += sign * info.contact_force()
    f_links_W = np.zeros(3)
    for row, link in enumerate(hand.tactile_links):
        R_WL = X_WB[int(plant.GetBodyByName(link).index())].rotation().matrix()
        f_links_W += R_WL @ wrenches[row, 3:]
    assert contacts.num_point_pair_contacts() > 0
    np.testing.assert_allclose(f_links_W, -f_object_W, atol=1e-9)
    touching = np.linalg.norm(wrenches[:, 3:], axis=1) > 1e-6
    assert 2 <= touching.sum() < len(hand.tactile_links), "a closed power grasp touches some links, not all"


def test_no_contact_gives_zero_wrenches(hand, can, grasp_at):
    runner = RolloutRunner(hand, can)
    runner.precheck(grasp_at([0.0, 0.0, 0.25]))
    wrenches = runner.diagram.GetOutputPort("hand.contact_wrenches").Eval(runner.context)
    assert wrenches.shape == (6 * 16,) and not wrenches.any()
