"""The simulator's and the tools' executables (``ros2 run uv_navigation vehicle_sim`` ...)."""

from uv_common.launch import entry

vehicle_sim = entry('uv_sim.vehicle_sim_node')
run_scenario = entry('uv_sim.tools.scenario')
bag_record = entry('uv_sim.tools.bag_record_node')
bag_play = entry('uv_sim.tools.bag_play_node')
bag_reindex = entry('uv_sim.tools.bag_reindex')
plot_run = entry('uv_sim.tools.plot_run')
run_campaign = entry('uv_sim.tools.campaign')
