interactions:
  - link: link_2
    start: {time: 0}
    pull: {target: [0, 0, 1]}
