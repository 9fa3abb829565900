//! streak-subdiv
