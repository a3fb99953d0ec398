# Every parameter of the aco_planner node at its default (generated from
# the schema (aco_planner/core/params.py, aco_planner/ros/node_config.py);
# test/ros/test_node_params.py checks that they agree).
aco_planner:
  ros__parameters:
    # planner: improved (fuzzy ACO, Eq. 1 with the distance factor and Eq. 2 with fuzzy Q), conventional (no distance factor, fixed Q) or exact (shortest path of the layered graph by dynamic programming)
    variant: 'improved'
    # ants per iteration
    ants: 20
    # maximum number of iterations (NC)
    iterations: 100
    # stop after this many iterations without a shorter best path (0: never)
    stall_iterations: 15
    # stop once the best path is as short as the exact optimum of the same graph, which every plan computes (beyond the paper; the paper preset turns it off)
    stop_at_optimum: true
    # seed of the numpy.random.Generator that draws every random number
    seed: 0
    # pheromone evaporation rate of Eq. 2 (the paper: 0.7)
    rho: 0.7
    # initial pheromone on every point
    tau0: 1.0
    # upper end of the fuzzy Q universe [0, q_max]
    q_max: 10.0
    # the fixed Q of the conventional ACO
    q_fixed: 5.0
    # breakpoints of the NC S/M/B triangles as fractions of [0, iterations]
    fuzzy_nc_points: [0.0, 0.5, 1.0]
    # breakpoints of the d S/M/B triangles as fractions of [L, d_max_factor * L], L the straight-line distance
    fuzzy_d_points: [0.0, 0.5, 1.0]
    # breakpoints of the Q S/M/B triangles as fractions of [0, q_max]
    fuzzy_q_points: [0.0, 0.5, 1.0]
    # upper end of the d universe as a multiple of the straight-line distance (the paper: 200 / 20)
    d_max_factor: 10.0
    # the improved ACO's distance factor: sum, the paper's D = 1 - PL / sum(PL), or max, D = 1 - PL / max(PL) (beyond the paper: D spans [0, 1] whatever the Allowed set size)
    distance_factor: 'sum'
    # pheromone floor as a fraction of the largest pheromone, as in MAX-MIN ant systems (0: off, as in the paper)
    tau_min_ratio: 0.02
    # extra deposit on the best-so-far path, in units of one ant's deposit (0: off, as in the paper)
    elitist_weight: 0.0
    # improve each iteration's best ant to the shortest path within local_search_radius cells of it before the deposit (beyond the paper)
    local_search: true
    # half-width of the local search corridor [cells], every axis
    local_search_radius: 2
    # most corridor rounds per local search (each recentres on the improved path)
    local_search_rounds: 20
    # Allowed-set window: the lateral offset in cells from one plane to the next (-1: the whole plane, as the paper reads)
    max_lateral_step: 2
    # axis perpendicular to the planes: x (the paper), y, z, or auto (the axis along which start and goal differ most)
    sweep_axis: 'auto'
    # the layers the ants step through: planes (the paper: the planes perpendicular to sweep_axis, routes monotone along it), geodesic (every step strictly closer to the goal by the geodesic distance over the free grid: admits every route) or auto (the planes where they are cheap: their Allowed sets built, or the world grid small against the route and not all voxels; geodesic when the planes are not tried or hold no path)
    layering: 'auto'
    # geodesic layering: keep the grid points on routes at most this fraction longer than the shortest grid route
    geodesic_slack: 0.02
    # geodesic layering: keep at most the routes this many cells longer than the shortest grid route, whatever geodesic_slack allows (0: no limit); the corridor is then as wide for a long route as for a short one, so that a plan costs in proportion to the route (beyond the paper)
    geodesic_extra: 0.5
    # geodesic layering: where the corridor holds more points than a tube of this radius in cells around the shortest grid route and its line of sight (and more than 2^17), keep only the tube, searched at once where the tube itself holds more than 2^17 points, so that a long route over open ground costs in proportion to its length; the exact optimum is then the tube's graph's, and the result's tube says so (0: always the whole corridor; beyond the paper)
    geodesic_tube: 3.0
    # geodesic layering: grid cells around the start-goal box of the first region (doubled while the region holds no route; grown to hold every route no longer than the best)
    region_margin: 4
    # drop from the Allowed sets the points from which the goal cannot be reached (beyond the paper: no ant dead-ends)
    prune_dead_ends: true
    # preferred distance from every obstacle beyond robot_radius [m]: paths keep it where the map has room and go closer, down to robot_radius, only where it has not (0: paths as short as the graph allows; beyond the paper)
    clearance: 0.0
    # how much length a path trades for clearance: a stretch at robot_radius from an obstacle costs 1 + this times its length, falling to 1 at robot_radius + clearance (2: a detour of up to twice the stretch to keep clearance)
    clearance_weight: 2.0
    # shorten the final path by exact line-of-sight shortcuts with the robot radius (the result then leaves the layered graph; the paper preset turns it off)
    shortcut: true
    # smallest turn radius of the path [m]: each corner becomes a circular arc at least this wide, collision-free with the robot radius; where one does not fit (a tight passage) it is as wide as fits and the result says the smallest achieved, turn_radius_min (0: corners kept; beyond the paper)
    min_turn_radius: 0.0
    # largest distance between two poses of the dense path [m] (what the node publishes and answers): the corners kept, each segment cut into equal pieces no longer than this; -1: the world's resolution; 0: the corners only
    path_spacing: -1.0
    # time limit of one plan [s]; on expiry the best path so far is returned with status TIMEOUT
    max_planning_time: 5.0
    # most memory a world may need [MiB], estimated before it is loaded (a bigger one is refused with what it would take); 0: three quarters of the machine's memory (or of the process's address-space limit)
    max_memory_mb: 0
    # most grid points of the region one plan builds; on a voxel world, most grid points its searches settle (the planes need the whole world grid within it)
    max_grid_points: 4000000
    # planner preset applied at startup under the parameters given explicitly: default (the best measured settings) or paper (the paper-faithful ones)
    preset: 'default'
    # a managed (lifecycle) node: it waits for configure and activate, as Nav2 servers do, and plans only while active; false: it configures and activates itself at startup; read at startup
    managed: false
    # frame of every input and output; messages in other frames are refused
    frame_id: 'map'
    # world YAML, MovingAI .3dmap or OctoMap .bt/.ot file (an OctoMap takes resolution and robot_radius from these parameters); a bare name (no "/", no suffix) is a bundled world of config/worlds; empty: no world until a world topic delivers one
    world_file: 'paper_terrain'
    # lower corner of the planning volume for topic worlds [m]; each coordinate within +-1e7, and the grid it makes at resolution within max_memory_mb
    bounds_min: [0.0, 0.0, 0.0]
    # upper corner of the planning volume for topic worlds [m]; each coordinate within +-1e7, and the grid it makes at resolution within max_memory_mb
    bounds_max: [20.0, 20.0, 20.0]
    # grid spacing of topic worlds and OctoMap files [m]; the grid it makes over the bounds must fit max_memory_mb
    resolution: 1.0
    # robot radius for topic worlds and OctoMap files [m]; at most the diagonal of the planning volume (topic worlds) or of the file's bounds
    robot_radius: 0.0
    # edge of the cells of occupied_cells [m] (0: resolution)
    cell_size: 0.0
    # how occupied_cells points are read: uniform (each one cell of cell_size), octree (the centres of OctoMap leaves as octomap_server publishes them: a pruned leaf fills its 2^k x 2^k x 2^k cells), auto (octree when every point is such a centre and pruned leaves are among them)
    cloud_cells: 'auto'
    # height to which the 2D map is extruded [m]
    map_height: 2.0
    # OccupancyGrid values >= this are occupied
    map_occupied_threshold: 65
    # treat unknown (-1) map cells as occupied
    map_unknown_is_occupied: false
    # world_file an OctoMap (.bt, .ot): treat its unknown space as occupied (default: free)
    octomap_unknown_is_occupied: false
    # subscribe to the world topics volatile instead of the map convention (reliable, transient_local, depth 1); read at startup
    world_topics_volatile: false
    # start of timer replanning: the start_pose topic or the start parameter
    start_source: 'topic'
    # start [m] when start_source is parameter
    start: [0.0, 10.0, 0.0]
    # timer replanning period [s] (0: no timer)
    replan_period: 1.0
    # the planner id the Nav2 actions answer to with the configured variant (a goal's empty planner_id too); a variant's name (improved, conventional, exact) plans that variant for the goal; another id: INVALID_PLANNER.  GridBased is the id of Nav2's default planner, which a stock behaviour tree asks for
    planner_id: 'GridBased'
    # name of the nav2_msgs ComputePathToPose action server (compute_path_to_pose: the name Nav2's behaviour trees call); read at startup
    compute_path_to_pose_action: '~/compute_path_to_pose'
    # name of the nav2_msgs ComputePathThroughPoses action server (compute_path_through_poses: the name Nav2 uses); read at startup
    compute_path_through_poses_action: '~/compute_path_through_poses'
    # the robot's frame: a Nav2 goal with use_start false starts at its pose in frame_id, from TF where tf2_ros is installed, else from the newest start_pose or odom_topic message
    robot_base_frame: 'base_link'
    # nav_msgs/Odometry topic whose last pose (in frame_id) is the robot's current pose for use_start false when TF has none (empty: none); read at startup
    odom_topic: 'odom'
    # GetPlan requests that may wait while a plan runs; more are refused (waiting requests hold no executor thread)
    max_queue: 4
    # refuse occupied_cells clouds with more points (or more cells once pruned leaves are expanded), and obstacle MarkerArrays whose voxel cube lists (one edge, not rotated) hold more cubes
    max_points_per_cloud: 1000000
    # refuse obstacle MarkerArrays with more markers (the points of sphere lists and of other cube lists counted)
    max_markers_per_array: 100000
    # publish ~/markers (obstacles, path, start and goal)
    publish_markers: true
    # ~/markers: a voxel world of more cells is drawn in cubes of 2^k cells, each shown where any of its cells is occupied (planning always uses the cells)
    max_marker_cubes: 20000
    # refuse OccupancyGrid maps of more cells (width x height; 16 M: a 4000 x 4000 map) or whose occupied runs along the rows (each one box of the collision world) are more than max_markers_per_array
    max_map_cells: 16000000
    # refuse world files bigger than this [MiB] (regular files only: no devices, FIFOs, sockets or directories); read and built off the executor
    max_world_file_mb: 512
    # refuse ComputePathThroughPoses goals with more goals than this (UNKNOWN, with the reason); all legs share one max_planning_time
    max_poses: 1000
    # ~/is_path_valid reads each request straight from the C message into numpy where its layout checks out (false: rclpy's conversion, six Python objects a pose); read at startup
    fast_path_reader: true
