"""``python -m aco_planner``: the command line."""

import sys

if __name__ == '__main__':
    if sys.argv[1:2] == ['node']:
        # the node handles signals before its heavy imports (ros/entry.py)
        from .ros.entry import main as node_main
        sys.exit(node_main(['aco_planner_node'] + sys.argv[2:]))
    from .cli import main
    sys.exit(main())
