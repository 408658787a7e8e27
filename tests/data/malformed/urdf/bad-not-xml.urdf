robot: {links: []}
