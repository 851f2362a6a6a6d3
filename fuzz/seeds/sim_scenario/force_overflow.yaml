interactions:
  - link: link_7
    start: {time: 0}
    pull: {target: [1e300, 0, 1]}
    stiffness: 1e300
