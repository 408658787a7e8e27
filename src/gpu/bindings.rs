//! Every pass's bindings, declared once on the Rust side by the names the WGSL gives them:
//! a bind group is made from buffers named like the shader's variables ([`Entry::bind`]), and
//! `tests/gpu.rs` checks these lists against what naga finds in each shader (declared, in
//! order, and used by each entry point), so a binding added, removed or reordered on one side
//! only fails a test. The device limits the GPU path needs are derived from here.

/// How a shader reads a binding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Uniform,
    /// Read-only storage.
    Storage,
    /// Read-write storage.
    StorageRw,
}

/// `@group(0) @binding(n) var ... name`, `n` its position in [`Shader::bindings`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    pub name: &'static str,
    pub kind: Kind,
}

const fn uniform(name: &'static str) -> Binding {
    Binding { name, kind: Kind::Uniform }
}

const fn storage(name: &'static str) -> Binding {
    Binding { name, kind: Kind::Storage }
}

const fn storage_rw(name: &'static str) -> Binding {
    Binding { name, kind: Kind::StorageRw }
}

/// A WGSL file of `shaders/` and the bindings it declares in group 0.
#[derive(Debug)]
pub struct Shader {
    pub name: &'static str,
    pub source: &'static str,
    pub bindings: &'static [Binding],
}

/// An entry point and the bindings it uses (a subset of its shader's, by name, in binding order).
#[derive(Debug)]
pub struct Entry {
    pub shader: &'static Shader,
    pub name: &'static str,
    pub uses: &'static [&'static str],
}

pub const MAP_BUILD: Shader = Shader {
    name: "map_build",
    source: include_str!("../../shaders/map_build.wgsl"),
    bindings: &[uniform("params"), storage_rw("rays"), storage_rw("visible")],
};

pub const FRAME_EVIDENCE: Shader = Shader {
    name: "frame_evidence",
    source: include_str!("../../shaders/frame_evidence.wgsl"),
    bindings: &[
        uniform("params"),
        storage("depth_in"),
        storage("robot_in"),
        storage_rw("evidence_depth"),
        storage_rw("observed"),
    ],
};

pub const QUERY: Shader = Shader {
    name: "query",
    source: include_str!("../../shaders/query.wgsl"),
    bindings: &[
        uniform("params"),
        storage("boundaries"),
        storage("secondaries"),
        storage("rays"),
        storage("visible"),
        storage("evidence_depth"),
        storage("observed"),
        storage("points"),
        storage_rw("partials"),
    ],
};

pub const QUERY_REDUCE: Shader = Shader {
    name: "query_reduce",
    source: include_str!("../../shaders/query_reduce.wgsl"),
    bindings: &[uniform("params"), storage("points"), storage("partials"), storage_rw("accums")],
};

/// Every WGSL file of the GPU path.
pub const SHADERS: [&Shader; 4] = [&MAP_BUILD, &FRAME_EVIDENCE, &QUERY, &QUERY_REDUCE];

pub const CORNER_RAYS: Entry = Entry { shader: &MAP_BUILD, name: "corner_rays", uses: &["params", "rays"] };
pub const VISIBLE_INTERVALS: Entry =
    Entry { shader: &MAP_BUILD, name: "visible_intervals", uses: &["params", "rays", "visible"] };
pub const FRAME_EVIDENCE_ENTRY: Entry = Entry {
    shader: &FRAME_EVIDENCE,
    name: "frame_evidence",
    uses: &["params", "depth_in", "robot_in", "evidence_depth", "observed"],
};
pub const QUERY_ENTRY: Entry = Entry {
    shader: &QUERY,
    name: "query",
    uses: &["params", "boundaries", "secondaries", "rays", "visible", "evidence_depth", "observed", "points", "partials"],
};
pub const QUERY_REDUCE_ENTRY: Entry =
    Entry { shader: &QUERY_REDUCE, name: "query_reduce", uses: &["params", "points", "partials", "accums"] };

/// Every entry point of the GPU path.
pub const ENTRIES: [&Entry; 5] = [&CORNER_RAYS, &VISIBLE_INTERVALS, &FRAME_EVIDENCE_ENTRY, &QUERY_ENTRY, &QUERY_REDUCE_ENTRY];

impl Entry {
    /// `(binding number, binding)` of each binding the entry point uses.
    pub fn bindings(&self) -> impl Iterator<Item = (u32, Binding)> + '_ {
        self.uses.iter().map(|name| {
            let n = self.shader.bindings.iter().position(|b| b.name == *name);
            let n = n.unwrap_or_else(|| panic!("{}: `{name}` is not a binding of {}.wgsl", self.name, self.shader.name));
            (n as u32, self.shader.bindings[n])
        })
    }

    /// Storage bindings the entry point uses.
    pub fn storage_count(&self) -> u32 {
        self.bindings().filter(|(_, b)| b.kind != Kind::Uniform).count() as u32
    }

    /// A bind group of `buffers`, each named like the WGSL variable it binds. A missing, extra
    /// or misnamed buffer is a bug of the GPU path's host code (a panic, not an input error).
    pub fn bind(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        buffers: &[(&str, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let given: Vec<&str> = buffers.iter().map(|(n, _)| *n).collect();
        assert_eq!(given, self.uses, "{}: buffers given against the bindings it uses", self.name);
        let entries: Vec<wgpu::BindGroupEntry> = self
            .bindings()
            .zip(buffers)
            .map(|((binding, _), (_, buffer))| wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(self.name), layout, entries: &entries })
    }
}

/// Storage bindings per shader stage the GPU path needs: the most any entry point uses.
pub fn storage_bindings_needed() -> u32 {
    ENTRIES.iter().map(|e| e.storage_count()).max().unwrap_or(0)
}
