"""The bench's in-tree evaluation figure replays exactly the steps that built a tree."""

from cormcts_ros.planner import PlannerConfig, StepModel, make_planner
from cormcts_ros.tools.bench import tree_steps
from support.scenes import nominal_scene


def tree_nodes(root):
    nodes, stack = [], [root]
    while stack:
        node = stack.pop()
        nodes.extend(node.children)
        stack.extend(node.children)
    return nodes


def test_replayed_steps_reproduce_every_node_of_the_tree():
    config = PlannerConfig()
    scene = nominal_scene("exit")
    planner = make_planner("cor_mcts", config)
    planner.plan(scene)
    root = planner.last_root
    steps = tree_steps(root)
    nodes = tree_nodes(root)
    assert len(steps) == len(nodes) > 20
    model = StepModel(scene, config)
    replayed = {
        (state, maneuver): model.step(state, maneuver, config.maneuver.samples_per_step).state
        for state, maneuver in steps
    }
    assert all(replayed[(node.parent.state, node.maneuver)] == node.state for node in nodes)
