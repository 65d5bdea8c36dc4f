# Parameters of the player node: `--ros-args --params-file config/player.yaml`.
# "/**/player_node" matches the node in any namespace (a car is a namespace: -r __ns:=/car05).
# Made from the parameter declarations (carbody_monitor.nodes.param_files, `make params`): edit those.
/**/player_node:
  ros__parameters:
    bag: ""             # bag folder or .mcap file to play
    rate: 1.0           # playback speed factor (allowed: > 0 and <= 1000)
    loop: false         # start again at the end
    topics: []          # topics to play (empty = all)
    exclude: []         # topics not to play
    prefix: ""          # namespace prefix, e.g. /car05 to replay as another car
    clock: false        # publish /clock with the bag time
    start_delay_s: 5.0  # wait at most this long for the graph's subscribers to match before playing [s] (allowed: >= 0 and <= 60)
